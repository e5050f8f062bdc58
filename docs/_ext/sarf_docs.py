"""Pages and tables of the sarf-gym docs that are built from the code and from ``results/`` at build time.

Nothing here is committed as generated text: a page asks for a block with a fenced directive ::

    ```{sarf-generated} NAME ARG...
    ```

and the ``source-read`` hook replaces that block with Markdown made now, from one source of truth:

``plant-facts``
    figures of the paper's arm (inertia, stiffest mode, the mass error's effect), computed from the model;
``env-summary``, ``env-spec``, ``env-options``
    the class docstring of :class:`ScaraRRPEnv` (its Gymnasium-style sections) and the fields of
    ``ScaraRRPConfig``, as Gymnasium's ``docs/_scripts/gen_mds.py`` makes its env pages;
``scenarios``
    a table of every entry of ``sarf_gym.SCENARIOS`` with the options it sets;
``metrics METRIC START [AGENT-GLOB...]``
    a table of one metric of ``results/metrics.csv`` for one start: agents (those matching a glob, if any
    is given) x scenarios, worst joint, mean over evaluation seeds and then over trained seeds;
``trained-agents``
    the budget, wall time, seeds and commits of every label under ``agents/models/``, from its metadata;
``figures GLOB``
    every figure of ``results/figures/`` that matches ``GLOB``, in name order;
``battery-axes``, ``battery-rules``
    the robustness battery's axes and levels, its thresholds and sizes, from ``sarf_gym.evaluation.battery``;
``robustness-summary``, ``robustness-figures``
    ``results/robustness/summary.md`` and its figures, or a note where the battery has not run.

Markdown files of ``results/``, ``benchmarks/README.md`` and ``CHANGELOG.md`` are included with MyST's
``{include}``; the ``include-read`` hook drops their title (the page has its own) and renumbers their
headings to consecutive levels from 1, so that ``:heading-offset:`` places them under the page's.

Only names that every layout of the package exports are imported: ``sarf_gym.SCENARIOS``,
``sarf_gym.ScaraRRPConfig`` and ``sarf_gym.envs.ScaraRRPEnv``.
"""

from __future__ import annotations

import csv
import dataclasses
import inspect
import math
import re
import statistics
from collections import defaultdict
from fnmatch import fnmatch
from pathlib import Path

from docutils.parsers.rst import Directive
from sphinx.errors import ExtensionError

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "results"
FENCE = re.compile(r"^```\{sarf-generated\}[ \t]*(?P<args>[^\n]*)\n```[ \t]*$", re.M)
HEADING = re.compile(r"^(#{1,6})[ \t]+(.*)$")
#: Files whose headings the include hook normalises (paths relative to the repository root).
INCLUDED = ("results/", "benchmarks/README.md", "CHANGELOG.md")


# --- the environment page -------------------------------------------------------------------------------


def _env_doc() -> str:
    from sarf_gym.envs import ScaraRRPEnv

    return inspect.cleandoc(ScaraRRPEnv.__doc__)


def _env_sections() -> list[tuple[str, str]]:
    """``(title, body)`` of each ``## Title`` section of the env's class docstring (reStructuredText bodies)."""
    doc = _env_doc()
    parts = re.split(r"^## (.+)$", doc, flags=re.M)
    if len(parts) < 3:
        raise ExtensionError("ScaraRRPEnv's docstring has no '## ' sections")
    return [(parts[i].strip(), parts[i + 1].strip("\n")) for i in range(1, len(parts), 2)]


def _rst_block(body: str) -> str:
    fence = "````" if "```" in body else "```"
    return f"{fence}{{eval-rst}}\n{body}\n{fence}\n"


def env_summary(_args) -> str:
    """Gymnasium's table at the head of an env page: the spaces and how to make the env."""
    from sarf_gym.envs import ScaraRRPEnv

    env = ScaraRRPEnv(backend="numpy")
    try:
        act, obs = env.action_space, env.observation_space
        first = _env_doc().split("\n\n", 1)[0].replace("\n", " ")
        rows = [
            ("Action Space", f"`Box({act.low.min():g}, {act.high.max():g}, {act.shape}, {act.dtype})`"),
            ("Observation Space", f"`Box({obs.shape}, {obs.dtype})` (bounds from the reference and the limits)"),
            ("Control period", f"`{env.unwrapped.dt:g}` s ({round(1 / env.unwrapped.dt)} Hz)"),
            ("Render modes", ", ".join(f"`{m}`" for m in env.metadata["render_modes"])),
            ("Import", '`gymnasium.make("ScaraRRP-v0")`'),
            ("Batched", '`gymnasium.make_vec("ScaraRRP-v0", num_envs=N, vectorization_mode="vector_entry_point")`'),
        ]
    finally:
        env.close()
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return f"{first}\n\n| | |\n|---|---|\n{table}\n"


def env_spec(_args) -> str:
    """Every section of the docstring, each under its own heading, its body as reStructuredText."""
    out = []
    for title, body in _env_sections():
        out.append(f"## {title}\n\n{_rst_block(body)}")
    return "\n".join(out)


def _default_text(value) -> str:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return f"{type(value).__name__}(...)"
    text = repr(value)
    return text if len(text) <= 100 else text[:97] + "..."


def env_options(_args) -> str:
    """Every field of ``ScaraRRPConfig``: name, type and default as the env sees them."""
    from sarf_gym import ScaraRRPConfig

    defaults = ScaraRRPConfig()
    rows = []
    for f in dataclasses.fields(ScaraRRPConfig):
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        default = _default_text(getattr(defaults, f.name)).replace("|", "\\|")
        rows.append(f"| `{f.name}` | `{kind}` | `{default}` |")
    return "| option | type | default |\n|---|---|---|\n" + "\n".join(rows) + "\n"


# --- the plant -------------------------------------------------------------------------------------------


def plant_facts(_args) -> str:
    """Figures of the paper's arm computed now from the default config's nominal plant."""
    import numpy as np

    from sarf_gym import ScaraRRPConfig

    config = ScaraRRPConfig()
    plant, dt = config.plant, config.dt
    q2 = np.linspace(-np.pi, np.pi, 721)
    eig = np.array([np.linalg.eigvalsh(plant.mass_matrix(np.array([0.0, x, 0.0]))) for x in q2])
    stiff = max(
        np.linalg.eigvals(plant.viscous * np.linalg.inv(plant.mass_matrix(np.array([0.0, x, 0.0])))).real.max() for x in q2
    )
    true = plant.replace(m2=plant.m2 + config.mass_uncertainty)
    change = max(abs(getattr(true, k) / getattr(plant, k) - 1) for k in ("a", "b", "c"))
    return (
        "\n".join(
            [
                f"- a = {plant.a:.6g}, b = {plant.b:.6g}, c = {plant.c:.6g} (kg m²).",
                f"- The eigenvalues of M over every q2: {eig.min():.3g} to {eig.max():.3g}; M is positive definite.",
                f"- The stiffest mode, the largest eigenvalue of {plant.viscous:g} M⁻¹ (viscous friction over inertia): "
                f"{stiff:.4g} 1/s, so h·λ = {stiff * dt:.2g} at the default period h = {dt:g} s, far inside RK4's "
                "stability region.",
                f"- The paper's mass error Δm2 = {config.mass_uncertainty:g} kg changes a, b and c by at most "
                f"{100 * change:.2g} %.",
                f"- The Coulomb term's velocity error per reversal is below 2 · {plant.coulomb:g} · h / m_min = "
                f"{2 * plant.coulomb * dt / eig.min():.2g} m/s (rad/s) at h = {dt:g} s.",
            ]
        )
        + "\n"
    )


# --- scenarios --------------------------------------------------------------------------------------------


def _evaluated_scenarios() -> dict[str, int]:
    """``{scenario: number of evaluation seeds}`` of the committed ``results/metrics.csv``."""
    path = RESULTS / "metrics.csv"
    if not path.is_file():
        return {}
    seeds = defaultdict(set)
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            seeds[row["scenario"]].add(row["seed"])
    return {name: len(found) for name, found in seeds.items()}


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def scenarios(_args) -> str:
    from sarf_gym import SCENARIOS, ScaraRRPConfig

    defaults = ScaraRRPConfig()
    evaluated = _evaluated_scenarios()
    rows = []
    for name, scenario in SCENARIOS.items():
        settings = [f"`{key}={value!r}`" for key, value in scenario.options.items() if getattr(defaults, key, object()) != value]
        n = evaluated.get(name, 0)
        where = "no" if not n else f"yes, {n} seed{'s' if n > 1 else ''}"
        options = ", ".join(settings) or "the env's defaults"
        rows.append(f"| `{name}` | {_md_cell(scenario.description)} | {options} | {where} |")
    head = "| scenario | what it tests | options that differ from the env's defaults | in `results/` |\n|---|---|---|---|\n"
    return head + "\n".join(rows) + "\n"


# --- results ----------------------------------------------------------------------------------------------


def _read_metric(metric: str, start: str):
    """``{(agent, scenario): [value per trained seed]}``: worst joint, mean over the scenario's seeds."""
    path = RESULTS / "metrics.csv"
    if not path.is_file():
        raise ExtensionError(f"{path} is missing: run python baselines/evaluate.py")
    joints = defaultdict(list)
    agents, scen = {}, {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["metric"] != metric or row["start"] != start:
                continue
            agents.setdefault(row["agent"], None)
            scen.setdefault(row["scenario"], None)
            key = (row["agent"], row["scenario"], row["train_seed"], row["seed"])
            joints[key].append(float(row["value"]))
    if not joints:
        raise ExtensionError(f"results/metrics.csv has no rows of metric {metric!r} from start {start!r}")
    per_seed = defaultdict(list)  # (agent, scenario, train_seed) -> worst joint per evaluation seed
    for (agent, scenario, train_seed, _seed), values in joints.items():
        per_seed[(agent, scenario, train_seed)].append(max(values))
    per_train = defaultdict(list)
    for (agent, scenario, _train), values in per_seed.items():
        per_train[(agent, scenario)].append(statistics.fmean(values))
    return list(agents), list(scen), per_train


def _fmt(value: float, scientific: bool) -> str:
    if math.isinf(value) or math.isnan(value):
        return str(value)
    if scientific:
        return f"{value:.2e}"
    return f"{value:.2e}" if abs(value) >= 1e4 else f"{value:.3g}"


def metrics(args) -> str:
    if len(args) < 2:
        raise ExtensionError("sarf-generated metrics takes METRIC START [AGENT-GLOB...]")
    metric, start, *wanted = args
    agents, scenario_list, values = _read_metric(metric, start)
    if wanted:
        agents = [a for a in agents if any(fnmatch(a, w) for w in wanted)]
        if not agents:
            raise ExtensionError(f"no agent of results/metrics.csv matches {wanted}")
    head = "| agent | " + " | ".join(scenario_list) + " |\n|---|" + "---:|" * len(scenario_list) + "\n"
    rows, trained = [], {}
    scientific = "error" in metric
    for agent in agents:
        seeds = max(len(values[(agent, s)]) for s in scenario_list if (agent, s) in values)
        if seeds > 1:
            trained[agent] = seeds
        cells = [_fmt(statistics.fmean(values[(agent, s)]), scientific) if (agent, s) in values else "" for s in scenario_list]
        rows.append(f"| {agent} | " + " | ".join(cells) + " |")
    note = ""
    if trained:
        counts = sorted(set(trained.values()))
        note = (
            f"\nRL labels: the mean over their {' or '.join(map(str, counts))} trained seeds "
            f"({len(trained)} of the {len(agents)} agents above).\n"
        )
    return head + "\n".join(rows) + "\n" + note


def figures(args) -> str:
    if len(args) != 1:
        raise ExtensionError("sarf-generated figures takes one GLOB")
    found = sorted(p.name for p in (RESULTS / "figures").iterdir() if fnmatch(p.name, args[0]))
    if not found:
        raise ExtensionError(f"no figure in results/figures/ matches {args[0]!r}")
    out = []
    for name in found:
        caption = Path(name).stem.replace("_", ", ")
        out.append(f"```{{figure}} ../results/figures/{name}\n:alt: {caption}\n\n`{name}`\n```\n")
    return "\n".join(out)


def _agent_steps(n: int) -> str:
    return f"{n / 1e6:g} M" if n >= 1e6 else f"{n / 1e3:g} k" if n else "0"


def trained_agents(_args) -> str:
    """Per label of ``agents/models/``: algorithm, budget, wall time, seeds, arms and commits, from the
    ``metadata.json`` that training wrote beside each model."""
    import json

    labels = defaultdict(list)
    for path in sorted((ROOT / "agents" / "models").glob("*/*/seed*/metadata.json")):
        labels[path.parts[-4]].append(json.loads(path.read_text()))
    if not labels:
        raise ExtensionError("no trained agent under agents/models/")
    rows = []
    for label, metas in sorted(labels.items()):
        algos = sorted({m["algo"].upper() for m in metas})
        steps = sorted({(m["timesteps"], m["env_steps"]) for m in metas})
        walls = [m["wall_time_s"] / 60 for m in metas]
        arms = sorted({m.get("n_envs") for m in metas if m.get("n_envs")})
        commits = list(dict.fromkeys(m["git_commit"] for m in metas))
        residual = metas[0].get("residual") or {}
        base = f" on `{residual['base']}`" if residual.get("base") else ""
        budget = ", ".join(f"{_agent_steps(a)} ({_agent_steps(e)})" for a, e in steps)
        rows.append(
            f"| `{label}` | {'/'.join(algos)}{base} | {budget} | {min(walls):.1f}-{max(walls):.1f} min | "
            f"{len(metas)} | {', '.join(map(str, arms))} | {', '.join(commits)} |"
        )
    head = (
        "| label | algorithm | agent steps (env steps) per seed | wall time per seed | seeds | arms | commits |\n"
        "|---|---|---|---|---:|---|---|\n"
    )
    return head + "\n".join(rows) + "\n"


def _probe_runs(header: str) -> int:
    """The runs a probe YAML's second line names: ``Seed N.`` one, ``Seeds A (and B)`` two, ``Seeds A (to B``
    B - A + 1; anything else one."""
    spread = re.search(r"Seeds (\d+) \(to (\d+)", header)
    if spread:
        return int(spread[2]) - int(spread[1]) + 1
    return 2 if re.search(r"Seeds \d+ \(and \d+\)", header) else 1


def _label_steps(root: Path) -> dict[str, tuple[int, int]]:
    """Per algorithm, ``(agents, agent steps)`` of every trained agent below ``root``."""
    import json

    out = defaultdict(lambda: [0, 0])
    for path in sorted(root.glob("*/*/seed*/metadata.json")):
        meta = json.loads(path.read_text())
        out[meta["algo"]][0] += 1
        out[meta["algo"]][1] += int(meta["timesteps"])
    return out


#: The tables' names of the algorithms (``ppo_lstm`` is sb3-contrib's RecurrentPPO).
ALGO_NAMES = {"ppo": "PPO", "sac": "SAC", "td3": "TD3", "ppo_lstm": "RecurrentPPO"}


def tuning_budget(_args) -> str:
    """Per algorithm, the agent steps spent choosing and training its configs, from the files that hold them:
    the hyperparameter searches' summaries (``agents/models/sweeps/``), the probe YAMLs of ``experiments/``
    (the runs their first lines name, each at the YAML's ``n_timesteps``), and the agents of the scored and
    the retired labels."""
    import json

    import yaml

    searches = defaultdict(lambda: [0, 0])
    for path in sorted((ROOT / "agents" / "models" / "sweeps").glob("*.json")):
        summary = json.loads(path.read_text())
        for algo, budget in summary.get("budget", {}).items() if summary.get("kind") == "search" else ():
            searches[algo][0] += int(budget["trials"])
            searches[algo][1] += int(budget["agent_steps"])
    probes = defaultdict(lambda: [0, 0, 0])
    for path in sorted((ROOT / "experiments").glob("**/*.yml")):
        algo = path.name.split("-")[0]
        lines = path.read_text().splitlines()
        runs = _probe_runs(lines[1] if len(lines) > 1 else "")
        steps = int(yaml.safe_load(path.read_text())["ScaraRRP-v0"]["n_timesteps"])
        probes[algo][0] += 1
        probes[algo][1] += runs
        probes[algo][2] += runs * steps
    scored = _label_steps(ROOT / "agents" / "models")
    retired = _label_steps(ROOT / "agents" / "retired")
    rows = []
    for algo in sorted(set(searches) | set(probes) | set(scored)):
        cells = [searches[algo][1], probes[algo][2], scored[algo][1], retired[algo][1]]
        rows.append(
            f"| {ALGO_NAMES.get(algo, algo.upper())} | {searches[algo][0]} trials, {_agent_steps(searches[algo][1])} | "
            f"{probes[algo][0]} configs, {probes[algo][1]} runs, {_agent_steps(probes[algo][2])} | "
            f"{scored[algo][0]} agents, {_agent_steps(scored[algo][1])} | "
            f"{retired[algo][0]} agents, {_agent_steps(retired[algo][1])} | {_agent_steps(sum(cells))} |"
        )
    head = (
        "| algorithm | searches | probes (`experiments/`) | scored labels | retired labels | agent steps in all |\n"
        "|---|---|---|---|---|---:|\n"
    )
    return head + "\n".join(rows) + "\n"


# --- the robustness battery -------------------------------------------------------------------------------

ROBUSTNESS = RESULTS / "robustness"


def _battery():
    """``sarf_gym.evaluation.battery``, or None in a layout of the package that has no battery."""
    try:
        from sarf_gym.evaluation import battery
    except ImportError:
        return None
    return battery


NO_BATTERY = "*This checkout's package has no robustness battery (`sarf_gym.evaluation.battery`).*\n"


def battery_axes(_args) -> str:
    """The battery's axes and levels, from ``sarf_gym.evaluation.battery.AXES``."""
    battery = _battery()
    if battery is None:
        return NO_BATTERY
    AXES, REFERENCE_SPEED = battery.AXES, battery.REFERENCE_SPEED

    rows = []
    for axis in AXES:
        option = "the held-out reference played faster" if axis.option == REFERENCE_SPEED else f"`{axis.option}`"
        joints = " (every joint)" if axis.per_joint else ""
        levels = ", ".join(f"{level:g}" for level in axis.levels)
        rows.append(f"| `{axis.name}` | {_md_cell(axis.title)} | {option}{joints} | {levels} | {axis.unit} |")
    head = "| axis | what | sets | levels (nominal first) | unit |\n|---|---|---|---|---|\n"
    return head + "\n".join(rows) + "\n"


def battery_rules(_args) -> str:
    """The battery's episode length, success thresholds and sizes, from ``sarf_gym.evaluation.battery``."""
    import math

    battery = _battery()
    if battery is None:
        return NO_BATTERY
    band = battery.ERROR_BAND
    default, quick = battery.DEFAULT_SIZE, battery.QUICK_SIZE
    return (
        "\n".join(
            [
                f"- Episodes of **{battery.HORIZON:g} s** on `{battery.BASE_SCENARIO}`, each level changing one option.",
                f"- **Error band**: the worst-joint RMS error after 1 s at most **{band:g} rad** "
                f"({math.degrees(band):.2g} degrees; {band * 100:g} cm on joint 3).",
                f"- **Reversal rate**: the worst-joint significant torque reversals at most **{battery.REVERSAL_RATE:g} per "
                f"second** (a {battery.REVERSAL_RATE / 2:g} Hz oscillation).",
                f"- **Default size**: {default.references} held-out references, the classical agents "
                + ", ".join(f"`{a}`" for a in default.classical)
                + " and the RL labels "
                + ", ".join(f"`{a}`" for a in default.rl_labels)
                + " with every trained seed.",
                f"- **`--quick`**: {quick.references} reference, the agents "
                + ", ".join(f"`{a}`" for a in quick.classical)
                + ", no RL.",
            ]
        )
        + "\n"
    )


def robustness_summary(_args) -> str:
    """``results/robustness/summary.md`` without its title (its headings from level 2), or a note that the
    battery has not been run in this checkout."""
    path = ROBUSTNESS / "summary.md"
    if not path.is_file():
        return "*No battery results in this checkout: `python baselines/evaluate.py --battery` writes them.*\n"
    text = normalise_headings(path.read_text())
    return re.sub(r"^(#+) ", lambda m: "##" + m.group(1) + " ", text, flags=re.M)  # under the page's level 2


def robustness_figures(_args) -> str:
    """The overview and the per-axis figures of ``results/robustness/figures/``, if the battery has run."""
    folder = ROBUSTNESS / "figures"
    if not folder.is_dir():
        return "*No battery figures in this checkout.*\n"
    names = sorted(p.name for p in folder.glob("*.png"))
    names = [n for n in names if n == "overview.png"] + [n for n in names if n != "overview.png"]
    out = []
    for name in names:
        caption = "agents x axes" if name == "overview.png" else Path(name).stem
        out.append(f"```{{figure}} ../results/robustness/figures/{name}\n:alt: {caption}\n\n`{name}`\n```\n")
    return "\n".join(out)


GENERATORS = {
    "plant-facts": plant_facts,
    "env-summary": env_summary,
    "env-spec": env_spec,
    "env-options": env_options,
    "scenarios": scenarios,
    "metrics": metrics,
    "figures": figures,
    "trained-agents": trained_agents,
    "tuning-budget": tuning_budget,
    "battery-axes": battery_axes,
    "battery-rules": battery_rules,
    "robustness-summary": robustness_summary,
    "robustness-figures": robustness_figures,
}
#: What each generator reads, so that an edit of it rebuilds the page.
SOURCES = {
    "plant-facts": [],
    "env-summary": ["sarf_gym/envs/scara_rrp.py"],
    "env-spec": ["sarf_gym/envs/scara_rrp.py"],
    "env-options": ["sarf_gym/envs/scara_rrp.py"],
    "scenarios": ["results/metrics.csv"],
    "metrics": ["results/metrics.csv"],
    "figures": [],
    "trained-agents": [],
    "tuning-budget": [],
    "battery-axes": ["sarf_gym/evaluation/battery.py"],
    "battery-rules": ["sarf_gym/evaluation/battery.py"],
    "robustness-summary": ["results/robustness/summary.md"],
    "robustness-figures": [],
}


def _expand(app, docname: str, source: list[str]) -> None:
    text = source[0]
    if app.config.sarf_skip_api and docname == app.config.root_doc:
        text = re.sub(r"^api/\S*[ \t]*\n", "", text, flags=re.M)  # the toctree's API entries

    def replace(match: re.Match) -> str:
        name, *args = match.group("args").split()
        if name not in GENERATORS:
            raise ExtensionError(f"{docname}: unknown sarf-generated block {name!r}; known: {sorted(GENERATORS)}")
        for rel in SOURCES[name]:
            if (ROOT / rel).exists():
                app.env.note_dependency(str(ROOT / rel))
        return GENERATORS[name](args)

    source[0] = FENCE.sub(replace, text)


# --- included Markdown ------------------------------------------------------------------------------------


def normalise_headings(text: str) -> str:
    """``text`` without its first level-1 heading, the other headings renumbered to consecutive levels
    from 1 in the order of their depth (a file that goes from ``#`` to ``####`` gets ``#`` and ``##``)."""
    lines = text.splitlines()
    fenced = False
    marks = []
    for i, line in enumerate(lines):
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and HEADING.match(line):
            marks.append(i)
    if marks and HEADING.match(lines[marks[0]]).group(1) == "#":
        lines[marks[0]] = ""
        marks = marks[1:]
    levels = sorted({len(HEADING.match(lines[i]).group(1)) for i in marks})
    new = {level: n + 1 for n, level in enumerate(levels)}
    for i in marks:
        hashes, title = HEADING.match(lines[i]).groups()
        lines[i] = "#" * new[len(hashes)] + " " + title
    return "\n".join(lines) + "\n"


def _include_read(app, relative_path, parent_docname, content) -> None:
    path = (Path(app.srcdir) / relative_path).resolve()
    try:
        rel = path.relative_to(ROOT).as_posix()
    except ValueError:
        return
    if any(rel == p or (p.endswith("/") and rel.startswith(p)) for p in INCLUDED):
        content[0] = normalise_headings(content[0])


class _Unexpanded(Directive):
    """A ``sarf-generated`` block that the source-read hook did not replace (its fence was malformed)."""

    has_content = True
    optional_arguments = 10

    def run(self):
        raise self.error("sarf-generated: the block must be an empty fence: ```{sarf-generated} NAME ARGS``` then ```")


def _rubrics(app, what, name, obj, options, lines) -> None:
    """autodoc: the docstrings' ``## Section`` lines (Gymnasium's env sections) as rubrics."""
    for i, line in enumerate(lines):
        m = re.match(r"^(\s*)## (.+)$", line)
        if m:
            lines[i] = f"{m.group(1)}.. rubric:: {m.group(2)}"


def setup(app):
    app.setup_extension("sphinx.ext.autodoc")
    app.setup_extension("myst_parser")
    app.add_config_value("sarf_skip_api", False, "env")
    app.connect("source-read", _expand)
    app.connect("include-read", _include_read)
    app.connect("autodoc-process-docstring", _rubrics)
    app.add_directive("sarf-generated", _Unexpanded)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
