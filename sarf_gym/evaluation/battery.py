"""The graded robustness battery: one source of trouble at a time, swept from nominal to beyond what the best
agent holds, on the held-out references from both starts.

An axis (:class:`Axis`) is one env option (or the references' speed) with graded levels, the first of them
nominal: the value of the battery's base scenario, ``paper-disturbed``. Each level runs every agent on the
first ``references`` held-out references of each seed (:func:`~sarf_gym.evaluation.benchmark.episode_reference`),
from both starts, for :data:`HORIZON` s. The nominal level is the same episode on every axis: it runs once
and stands for the nominal point of each axis (:func:`battery_episodes`).

Scores, all pure functions of the rows (:func:`outcomes`, :func:`level_scores`, :func:`robustness_scores`):

- an episode succeeds (:func:`succeeded`) when it does not diverge, its worst-joint RMS error after 1 s is at
  most :data:`ERROR_BAND` and its worst-joint rate of significant torque reversals at most
  :data:`REVERSAL_RATE`;
- per agent, axis and level: the share of its episodes that succeed, and the median and quartiles of their
  worst-joint RMS errors after 1 s (order statistics: a diverged episode counts as an infinite error);
- per agent and axis, the robustness score: the area under the success curve over the level index,
  normalised to [0, 1] (:func:`robustness_score`), and an overall score, the mean over the axes. An agent with
  several runs (the trained seeds of an RL label) gets the score of each run, and as its score their
  interquartile mean with a 95 % stratified-bootstrap interval (rliable, as
  :mod:`~sarf_gym.evaluation.rl_statistics` reports the main job's).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from sarf_gym.evaluation.benchmark import DIVERGED, Episode, episode_results
from sarf_gym.tasks.scenarios import OPTION_NAMES

__all__ = [
    "Axis",
    "AXES",
    "BatterySize",
    "DEFAULT_SIZE",
    "QUICK_SIZE",
    "BatteryEpisode",
    "Outcome",
    "LevelScore",
    "Score",
    "BASE_SCENARIO",
    "HORIZON",
    "ERROR_BAND",
    "REVERSAL_RATE",
    "REFERENCE_SPEED",
    "OVERALL",
    "axes_named",
    "battery_episodes",
    "battery_rows",
    "BATTERY_METRICS",
    "run_battery",
    "outcomes",
    "succeeded",
    "level_scores",
    "robustness_score",
    "robustness_scores",
    "reference_label",
]

#: The scenario every level changes one thing of: the paper's robustness case (Gamma_d = 5 sin 2t, Delta m2).
BASE_SCENARIO = "paper-disturbed"
#: Episode length, s: the 1 s transient the error is measured after, then 2 s, at least one whole move of a
#: minimum-jerk reference (0.8-1.6 s and a dwell) and 2 to 4 periods of the band-limited ones. The main job's
#: 5 s would cost 5/3 of the time for the same verdicts: an agent that fails does so within the first 3 s.
HORIZON = 3.0
#: Success: the worst-joint RMS error after 1 s at most this, rad (m on joint 3). 1e-2 rad is 0.57 degrees,
#: 1 % of the references' swing (about +-1 rad): the settling band of the main job's tables; every agent
#: the main job ranks in its best half tracks the nominal held-out references well within it from the
#: reference start.
ERROR_BAND = 1e-2
#: Success: the worst-joint rate of significant torque reversals (``torque_significant_reversals_per_s``: sign
#: changes of the increments above half the joint's mean increment) at most this, 1/s. A smooth torque reverses
#: at the extrema of what it tracks, a few times a second (the held-out references reach 14 rad/s, about 2 Hz,
#: and their 16-component sums up to about 35 reversals a second); a sign law chatters at several hundred, and
#: so does a torque that passes measurement noise on at every step. 100 reversals a second, a 50 Hz
#: oscillation, is far above the first and below the second: it is chattering, and no tracking error makes it a
#: success.
REVERSAL_RATE = 100.0
#: The pseudo-option of the reference axis: the held-out reference played this many times faster.
REFERENCE_SPEED = "reference_speed"
#: The key of the overall score in :func:`robustness_scores`' results (beside the axes' names).
OVERALL = "overall"
#: The bootstrap's resamples for the RL labels' intervals, and its seed (the same rows give the same numbers).
BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0


@dataclass(frozen=True)
class Axis:
    """One axis of the battery: the env ``option`` it sets (or :data:`REFERENCE_SPEED`), its ``levels`` from
    the nominal (the first, the base scenario's value) to beyond what the best agent holds, their ``unit``,
    and a ``title`` for tables and figures. ``per_joint``: the level goes to every joint (``torque_limit``)."""

    name: str
    option: str
    levels: tuple[float, ...]
    unit: str
    title: str
    per_joint: bool = False

    def __post_init__(self) -> None:
        if self.option != REFERENCE_SPEED and self.option not in OPTION_NAMES:
            raise ValueError(f"axis {self.name!r}: option {self.option!r} is not an env option nor {REFERENCE_SPEED!r}")
        levels = tuple(float(v) for v in self.levels)
        steps = np.diff(levels)
        if len(levels) < 2 or not (np.all(steps > 0) or np.all(steps < 0)):
            raise ValueError(f"axis {self.name!r}: levels must be two or more, strictly monotone, got {self.levels!r}")
        object.__setattr__(self, "levels", levels)

    @property
    def nominal(self) -> float:
        """The nominal level: the first."""
        return self.levels[0]

    def episode_fields(self, level: float) -> dict:
        """The :class:`~sarf_gym.evaluation.benchmark.Episode` fields that set ``level`` (beside the horizon)."""
        if self.option == REFERENCE_SPEED:
            return {"reference_speed": float(level)}
        return {"options": ((self.option, (float(level),) * 3 if self.per_joint else float(level)),)}


#: The axes and their levels. Each ends where the best agent of the default run on that axis fails most
#: episodes (probed at the commit that set them: ``docs/robustness.md`` shows where each agent stops), but
#: the disturbance's frequency: at the paper's 5 N m no agent's error grows with it (the arm's inertia filters
#: a faster Gamma_d, its effect on q falls as 1/omega^2). Delays are whole periods of 1 ms.
AXES = (
    Axis("mass_uncertainty", "mass_uncertainty", (0.001, 0.4, 1.6, 6.4, 25.6), "kg", "link-mass error (kg on m2 = 0.8)"),
    Axis("payload", "payload", (0.0, 1.0, 2.0, 4.0, 8.0), "kg", "payload (kg on m3 = 0.5)"),
    Axis("friction_scale", "friction_scale", (1.0, 2.0, 4.0, 8.0, 12.0), "x", "friction scale (x F)"),
    Axis("disturbance_amplitude", "disturbance_amplitude", (5.0, 20.0, 40.0, 80.0, 160.0), "N m", "disturbance amplitude"),
    Axis("disturbance_frequency", "disturbance_frequency", (2.0, 5.0, 10.0, 20.0, 50.0), "rad/s", "disturbance frequency"),
    Axis("position_noise", "position_noise", (0.0, 1e-4, 1e-3, 1e-2, 3e-2), "rad", "position noise (std)"),
    Axis("velocity_noise", "velocity_noise", (0.0, 1e-3, 1e-2, 1e-1, 1.0), "rad/s", "velocity noise (std)"),
    Axis("actuator_delay", "actuator_delay", (0.0, 1e-3, 2e-3, 5e-3, 1e-2), "s", "actuator delay"),
    Axis("sensor_delay", "sensor_delay", (0.0, 1e-3, 2e-3, 5e-3, 1e-2), "s", "sensor delay"),
    Axis("torque_limit", "torque_limit", (100.0, 50.0, 25.0, 15.0, 10.0), "N m", "torque limit (every joint)", per_joint=True),
    Axis("reference_speed", REFERENCE_SPEED, (1.0, 1.5, 2.0, 3.0, 4.0), "x", "reference speed (held-out, x faster)"),
)


@dataclass(frozen=True)
class BatterySize:
    """How much of the battery a run holds: the held-out references per seed, the classical agents, and the
    RL labels (each with all its trained seeds, those that exist under the models' directory)."""

    references: int
    classical: tuple[str, ...]
    rl_labels: tuple[str, ...]


#: The default run: 3 references (one of each held-out kind), nine classical agents (the paper's law, its
#: best variant and its measured-signal learner, the classical references), the best residual, the best pure
#: RL label acting every 10 ms and the best PPO and SAC labels acting every 5 ms (``results/rl_statistics.md``),
#: with their five trained seeds each: what fits the aim of 10 minutes on 2 cores (``docs/robustness.md``
#: gives the measured time). ``--references 20`` runs the whole held-out draw of a seed, ``--agents`` any other agent.
DEFAULT_SIZE = BatterySize(
    references=3,
    classical=(
        "rbf-fuzzy-vsc",
        "rbf-fuzzy-vsc-kd",
        "rbf-fuzzy-vsc-measured",
        "fuzzy-vsc-nominal-kd",
        "smc-dob",
        "smc-integral",
        "smc-sat",
        "computed-torque",
        "pd",
    ),
    rl_labels=("ppo-residual-smc-dob", "ppo-tracking-64envs", "ppo-tracking-estimate-5ms", "sac-tracking-estimate-5ms"),
)
#: ``--quick``: one reference (a minimum-jerk one), three cheap classical agents, no RL label: a first look in
#: well under 90 s.
QUICK_SIZE = BatterySize(references=1, classical=("smc-dob", "fuzzy-vsc-nominal-kd", "pd"), rl_labels=())


def axes_named(names) -> tuple[Axis, ...]:
    """The axes of :data:`AXES` with these names, in the order of :data:`AXES` (a ValueError names an unknown one)."""
    known = {axis.name: axis for axis in AXES}
    unknown = [name for name in names if name not in known]
    if unknown:
        raise ValueError(f"unknown axis {unknown[0]!r}; known axes: {', '.join(known)}")
    return tuple(axis for axis in AXES if axis.name in set(names))


@dataclass(frozen=True)
class BatteryEpisode:
    """One episode to run and the ``(axis, level)`` points it stands for (every axis's nominal, for the
    nominal episode)."""

    episode: Episode
    points: tuple[tuple[str, float], ...]


def reference_label(index: int) -> str:
    """The ``scenario`` column of a battery row: which held-out reference the episode tracked."""
    return f"heldout-{index}"


def battery_episodes(
    agents, rl_agents: dict, axes, references: int, starts, seeds, trust_pickle: bool = False
) -> list[BatteryEpisode]:
    """Every episode of a battery run: per seed, held-out reference (the first ``references``), start and
    condition (the nominal, then each axis's other levels), every agent (an RL label once per trained seed,
    ``rl_agents[label]`` its directories). The nominal episode runs once for all axes."""
    nominal_points = tuple((axis.name, axis.nominal) for axis in axes)
    conditions = [({}, nominal_points)] + [
        (axis.episode_fields(level), ((axis.name, level),)) for axis in axes for level in axis.levels[1:]
    ]
    out = []
    for seed in seeds:
        for index in range(references):
            for start in starts:
                for fields, points in conditions:
                    options = (("horizon", HORIZON), *fields.get("options", ()))
                    speed = fields.get("reference_speed", 1.0)
                    for agent in agents:
                        for path in rl_agents.get(agent, [None]):
                            model = None if path is None else str(path)
                            episode = Episode(
                                agent,
                                model,
                                BASE_SCENARIO,
                                start,
                                seed,
                                trust_pickle and model is not None,
                                options,
                                index,
                                speed,
                            )
                            out.append(BatteryEpisode(episode, points))
    return out


#: The metrics a battery row holds: what the success rule reads, and the size of the error and the torque
#: beside it. Every metric of every episode made the default run's CSV 30 MB; these six make it a third.
#: The timing metric is left out too, so that the set is the same bytes however the episodes ran.
BATTERY_METRICS = (
    "rms_error_after_1s",
    "max_error_after_1s",
    "torque_tv_per_s",
    "torque_significant_reversals_per_s",
    "saturation_share",
    DIVERGED,
)


def battery_rows(jobs: list[BatteryEpisode], episode_rows: list[list[tuple]]) -> list[tuple]:
    """The battery's long-form rows: each episode's rows (:func:`~sarf_gym.evaluation.benchmark.run_episode`'s)
    of :data:`BATTERY_METRICS`, once per point it stands for, with ``scenario`` the reference
    (:func:`reference_label`) and the point's ``axis`` and ``level`` after ``train_seed``."""
    out = []
    for job, rows in zip(jobs, episode_rows):
        label = reference_label(job.episode.reference)
        kept = [row for row in rows if row[5] in BATTERY_METRICS]
        for axis, level in job.points:
            out += [(a, label, start, seed, j, m, v, ts, axis, level) for a, _, start, seed, j, m, v, ts in kept]
    return out


def run_battery(jobs: list[BatteryEpisode], progress: bool = True, workers: int = 1, runner=None) -> list[tuple]:
    """Run the episodes (in ``workers`` processes or by ``runner``, as the main job's) and return the rows."""
    results = episode_results([job.episode for job in jobs], set(), progress, workers, runner)
    return battery_rows(jobs, [rows for rows, _ in results])


# --- scores -------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """What one episode's rows say: its worst-joint RMS error after 1 s (inf if not finite), worst-joint rate
    of significant torque reversals (NaN if not measured), and whether it diverged."""

    error: float
    reversals: float
    diverged: bool


def succeeded(outcome: Outcome) -> bool:
    """No divergence, the error within :data:`ERROR_BAND`, the reversals within :data:`REVERSAL_RATE`."""
    return not outcome.diverged and outcome.error <= ERROR_BAND and outcome.reversals <= REVERSAL_RATE


#: The metric of the reversal rule.
REVERSALS = "torque_significant_reversals_per_s"
_MEASURED = ("rms_error_after_1s", REVERSALS, DIVERGED)


def outcomes(rows) -> dict[tuple, Outcome]:
    """Per episode ``(agent, train_seed, axis, level, reference, start, seed)``, its :class:`Outcome`, from the
    battery's rows (worst joint of each metric; a NaN error, an episode that ended within 1 s, counts as inf)."""
    worst = defaultdict(lambda: {name: -math.inf for name in _MEASURED})
    for agent, reference, start, seed, _joint, metric, value, train_seed, axis, level in rows:
        if metric in _MEASURED:
            key = (agent, str(train_seed), axis, float(level), reference, start, int(seed))
            value = float(value)
            worst[key][metric] = max(worst[key][metric], value if not math.isnan(value) else math.inf)
    out = {}
    for key, values in worst.items():
        error = values["rms_error_after_1s"]
        reversals = values[REVERSALS]
        out[key] = Outcome(
            error if math.isfinite(error) else math.inf,
            reversals if math.isfinite(reversals) else math.nan,
            values[DIVERGED] > 0,
        )
    return out


@dataclass(frozen=True)
class LevelScore:
    """One agent at one level of one axis, over its episodes (and trained seeds): the share that succeed,
    the median and quartiles of the worst-joint RMS error after 1 s, and how many episodes."""

    success: float
    median: float
    q1: float
    q3: float
    episodes: int


def level_scores(results: dict[tuple, Outcome]) -> dict[tuple, LevelScore]:
    """Per ``(agent, axis, level)``, its :class:`LevelScore` over every episode (and trained seed) there.
    Quartiles are order statistics (numpy's ``inverted_cdf``), so that infinite errors (divergence) count
    without making the quartiles NaN."""
    grouped = defaultdict(list)
    for (agent, _run, axis, level, *_), outcome in results.items():
        grouped[(agent, axis, level)].append(outcome)
    out = {}
    for key, group in grouped.items():
        errors = np.array([o.error for o in group])
        q1, median, q3 = np.quantile(errors, [0.25, 0.5, 0.75], method="inverted_cdf")
        success = float(np.mean([succeeded(o) for o in group]))
        out[key] = LevelScore(success, float(median), float(q1), float(q3), len(group))
    return out


def robustness_score(success_rates) -> float:
    """The area under the success curve over the level index (0, 1, ..., L - 1), by the trapezoid rule,
    over L - 1: 1 when every level succeeds, 0 when none does. The index, not the level's value, is the
    abscissa: the levels are graded steps, most of them geometric, so each step counts alike."""
    rates = np.asarray(success_rates, dtype=float)
    if rates.ndim != 1 or rates.size < 2:
        raise ValueError(f"a success curve needs two or more levels, got {success_rates!r}")
    return float((rates.sum() - 0.5 * (rates[0] + rates[-1])) / (rates.size - 1))


def run_scores(results: dict[tuple, Outcome], axes) -> dict[tuple, float]:
    """Per ``(agent, run, axis name)``, the :func:`robustness_score` of that run (a classical agent's one run,
    a trained seed), and per ``(agent, run, OVERALL)`` the mean over ``axes``."""
    success = defaultdict(list)
    for (agent, run, axis, level, *_), outcome in results.items():
        success[(agent, run, axis, level)].append(succeeded(outcome))
    runs = sorted({key[:2] for key in success})
    out = {}
    for agent, run in runs:
        for axis in axes:
            missing = [v for v in axis.levels if (agent, run, axis.name, v) not in success]
            if missing:
                raise ValueError(f"agent {agent!r} (run {run!r}) has no episodes of axis {axis.name!r} at level(s) {missing}")
            curve = [np.mean(success[(agent, run, axis.name, v)]) for v in axis.levels]
            out[(agent, run, axis.name)] = robustness_score(curve)
        out[(agent, run, OVERALL)] = float(np.mean([out[(agent, run, axis.name)] for axis in axes]))
    return out


@dataclass(frozen=True)
class Score:
    """An agent's robustness score on an axis (or overall): the score itself (one run), or the IQM over its
    runs with a 95 % stratified-bootstrap interval; ``runs`` says how many runs."""

    value: float
    low: float
    high: float
    runs: int


def robustness_scores(results: dict[tuple, Outcome], axes, reps: int = BOOTSTRAP_REPS) -> dict[tuple, Score]:
    """Per ``(agent, axis name or OVERALL)``, its :class:`Score`: a one-run agent's score, or for an agent
    with several runs (an RL label's trained seeds) the IQM over them and its interval (rliable, seeded)."""
    from sarf_gym.evaluation.rl_statistics import iqm_intervals

    per_run = run_scores(results, axes)
    grouped = defaultdict(list)
    for (agent, _run, axis), value in sorted(per_run.items()):
        grouped[(agent, axis)].append(value)
    out = {}
    several = {key: np.array(values)[:, None] for key, values in grouped.items() if len(values) > 1}
    intervals = iqm_intervals({f"{a}\0{x}": v for (a, x), v in several.items()}, reps, BOOTSTRAP_SEED) if several else {}
    for (agent, axis), values in grouped.items():
        if len(values) == 1:
            out[(agent, axis)] = Score(values[0], values[0], values[0], 1)
        else:
            value, low, high = intervals[f"{agent}\0{axis}"]
            out[(agent, axis)] = Score(value, low, high, len(values))
    return out
