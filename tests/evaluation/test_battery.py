"""The robustness battery (sarf_gym.evaluation.battery): its axes as data, the expansion into episodes, the
scores on a small synthetic table, the CLI's refusals, and a tiny run into a temporary directory."""

import csv
import importlib.util
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from sarf_gym.evaluation import battery, benchmark, cli
from sarf_gym.evaluation.battery import (
    AXES,
    ERROR_BAND,
    OVERALL,
    REFERENCE_SPEED,
    REVERSAL_RATE,
    Axis,
    Outcome,
    battery_episodes,
    battery_rows,
    level_scores,
    outcomes,
    robustness_score,
    robustness_scores,
    succeeded,
)
from sarf_gym.evaluation.benchmark import DIVERGED, Episode, episode_reference
from sarf_gym.reporting import report
from sarf_gym.tasks.heldout import heldout_reference
from sarf_gym.tasks.references import MinimumJerkReference, SineReference, time_scaled
from sarf_gym.tasks.scenarios import ScaraRRPConfig, make_config

ROOT = Path(__file__).resolve().parents[2]


# --- the axes ---------------------------------------------------------------------------------------------


def test_every_axis_has_five_graded_levels_from_the_base_scenarios_value():
    base = make_config(battery.BASE_SCENARIO)
    assert len(AXES) == len({axis.name for axis in AXES}) == 11
    for axis in AXES:
        assert len(axis.levels) >= 5, axis.name
        if axis.option == REFERENCE_SPEED:
            assert axis.nominal == 1.0
        elif axis.per_joint:
            assert getattr(base, axis.option) == (axis.nominal,) * 3
        else:
            assert getattr(base, axis.option) == axis.nominal, axis.name
        for level in axis.levels:  # every level is a valid env (the delays whole periods of 1 ms)
            make_config(battery.BASE_SCENARIO, **dict(axis.episode_fields(level).get("options", ())))
    delays = [axis for axis in AXES if axis.option in ("actuator_delay", "sensor_delay")]
    assert len(delays) == 2 and all(axis.levels[0] == 0.0 and axis.levels[-1] >= 5e-3 for axis in delays)


def test_an_axis_refuses_an_unknown_option_and_unordered_levels():
    with pytest.raises(ValueError, match="option 'gravity' is not an env option"):
        Axis("g", "gravity", (1.0, 2.0), "m/s^2", "gravity")
    with pytest.raises(ValueError, match="strictly monotone"):
        Axis("payload", "payload", (0.0, 2.0, 1.0), "kg", "payload")
    with pytest.raises(ValueError, match="unknown axis 'moon'; known axes: mass_uncertainty"):
        battery.axes_named(["payload", "moon"])
    assert battery.axes_named(["torque_limit", "payload"]) == (AXES[1], AXES[9])  # in the order of AXES


# --- the episodes ------------------------------------------------------------------------------------------

SMALL = (
    Axis("payload", "payload", (0.0, 1.0, 2.0), "kg", "payload"),
    Axis("torque_limit", "torque_limit", (100.0, 50.0), "N m", "torque limit", per_joint=True),
    Axis("reference_speed", REFERENCE_SPEED, (1.0, 2.0), "x", "reference speed"),
)


def test_the_expansion_runs_the_nominal_once_and_every_other_level_of_every_axis():
    rl = {"ppo-x": [Path("m/seed0"), Path("m/seed1")]}
    jobs = battery_episodes(["pd", "ppo-x"], rl, SMALL, references=2, starts=("reference", "rest"), seeds=[3], trust_pickle=True)
    conditions = 1 + 2 + 1 + 1
    assert len(jobs) == conditions * 2 * 2 * 3  # x references x starts x runs (pd, two seeds of ppo-x)
    nominal = [job for job in jobs if len(job.points) > 1]
    assert len(nominal) == 2 * 2 * 3
    assert all(job.points == (("payload", 0.0), ("torque_limit", 100.0), ("reference_speed", 1.0)) for job in nominal)
    assert all(job.episode.options == (("horizon", battery.HORIZON),) for job in nominal)
    episodes = [job.episode for job in jobs]
    assert {e.reference for e in episodes} == {0, 1} and {e.seed for e in episodes} == {3}
    assert {e.scenario for e in episodes} == {"paper-disturbed"}
    limits = [e for e, job in zip(episodes, jobs) if job.points == (("torque_limit", 50.0),)]
    assert len(limits) == 12 and all(e.options == (("horizon", 3.0), ("torque_limit", (50.0, 50.0, 50.0))) for e in limits)
    fast = [e for e, job in zip(episodes, jobs) if job.points == (("reference_speed", 2.0),)]
    assert len(fast) == 12 and all(e.reference_speed == 2.0 and e.options == (("horizon", 3.0),) for e in fast)
    assert {(e.model, e.trust_pickle) for e in episodes} == {(None, False), ("m/seed0", True), ("m/seed1", True)}
    assert len(set(episodes)) == len(episodes)  # hashable, and no episode twice


def test_an_episode_stays_small_and_rebuilds_its_reference_where_it_runs():
    plain = Episode("pd", None, "paper-disturbed", "rest", 0)
    assert (plain.options, plain.reference, plain.reference_speed) == ((), None, 1.0) and plain.env_options() == {}
    episode = Episode("pd", None, "paper-disturbed", "rest", 4, options=(("payload", 2.0),), reference=2, reference_speed=1.5)
    assert pickle.loads(pickle.dumps(episode)) == episode and len(pickle.dumps(episode)) < 400
    options = episode.env_options()
    drawn = heldout_reference(4, 2, ScaraRRPConfig(horizon=benchmark.HELDOUT_DRAW_HORIZON))
    assert options == {"payload": 2.0, "reference": time_scaled(drawn, 1.5)}
    assert episode_reference(4, 2) == drawn


def test_a_faster_reference_plays_the_same_path_sooner():
    t = np.linspace(0.0, 2.0, 401)
    for reference in (heldout_reference(0, 0), heldout_reference(0, 1)):
        assert isinstance(reference, (MinimumJerkReference, SineReference))
        fast = time_scaled(reference, 2.5)
        q, qd, qdd = reference.evaluate(2.5 * t)
        q2, qd2, qdd2 = fast.evaluate(t)
        np.testing.assert_allclose(q2, q, atol=1e-12)
        np.testing.assert_allclose(qd2, 2.5 * qd, atol=1e-9)
        np.testing.assert_allclose(qdd2, 6.25 * qdd, atol=1e-7)
    with pytest.raises(ValueError, match="speed must be a finite number > 0, got 0"):
        time_scaled(heldout_reference(0, 1), 0)


def test_a_held_out_episode_reports_whether_it_diverged():
    calm = Episode("pd", None, "paper-disturbed", "reference", 0, options=(("horizon", 1.2),), reference=2)
    # a viscous term 200 times the paper's is too stiff for RK4 at 1 ms: the arm leaves its box
    wild = Episode(
        "pd", None, "paper-disturbed", "reference", 0, options=(("horizon", 1.2), ("friction_scale", 200.0)), reference=2
    )
    for episode, diverged in ((calm, 0.0), (wild, 1.0)):
        rows, _ = benchmark.run_episode(episode, keep_trajectory=False)
        assert [r[6] for r in rows if r[5] == DIVERGED] == [diverged] * 3
    rows, _ = benchmark.run_episode(Episode("pd", None, "paper-disturbed", "reference", 0, options=(("horizon", 1.2),)), False)
    assert DIVERGED not in {r[5] for r in rows}  # the main job's episodes keep their metrics


# --- the scores, on a synthetic table ----------------------------------------------------------------------

TINY = (
    Axis("payload", "payload", (0.0, 1.0, 2.0), "kg", "payload"),
    Axis("sensor_delay", "sensor_delay", (0.0, 1e-3, 2e-3), "s", "sensor delay"),
)


def synthetic_rows(table) -> list[tuple]:
    """Battery rows from ``{(agent, run, axis, level, reference): (error, reversals, diverged)}``: the given
    worst joint on joint 2, smaller values on joints 1 and 3."""
    rows = []
    for (agent, run, axis, level, reference), (error, reversals, diverged) in table.items():
        for joint, share in ((1, 0.5), (2, 1.0), (3, 0.1)):
            values = {"rms_error_after_1s": error * share, battery.REVERSALS: reversals * share}
            values[DIVERGED] = float(diverged)
            values["rms_torque"] = 1e6  # not part of any score
            for metric, value in values.items():
                rows.append((agent, reference, "rest", 0, joint, metric, value, run, axis, level))
    return rows


def synthetic_table():
    """Agent "a" (one run) holds payload to level 1 and every delay; RL label "r" has four runs that hold
    payload to levels 0, 1, 2 and 2 and every delay (run "3" with one diverged reference at the last)."""
    good, bad = (1e-3, 5.0, False), (0.2, 5.0, False)
    table = {}
    for reference in ("heldout-0", "heldout-1"):
        for level in TINY[0].levels:
            table[("a", "", "payload", level, reference)] = good if level <= 1.0 else bad
            for run, holds in (("0", 0.0), ("1", 1.0), ("2", 2.0), ("3", 2.0)):
                table[("r", run, "payload", level, reference)] = good if level <= holds else bad
        for level in TINY[1].levels:
            table[("a", "", "sensor_delay", level, reference)] = good
            for run in "0123":
                table[("r", run, "sensor_delay", level, reference)] = good
    table[("r", "3", "sensor_delay", 2e-3, "heldout-1")] = (math.nan, math.nan, True)
    return table


def test_success_needs_no_divergence_an_error_within_the_band_and_few_reversals():
    assert succeeded(Outcome(ERROR_BAND, REVERSAL_RATE, False))
    assert not succeeded(Outcome(ERROR_BAND * 1.001, 1.0, False))
    assert not succeeded(Outcome(1e-4, REVERSAL_RATE + 1, False))
    assert not succeeded(Outcome(1e-4, 1.0, True))
    assert not succeeded(Outcome(1e-4, math.nan, False))


def test_outcomes_take_the_worst_joint_and_count_a_nan_error_as_infinite():
    found = outcomes(synthetic_rows(synthetic_table()))
    assert len(found) == 2 * (3 + 3) * 5  # references x levels x runs
    assert found[("a", "", "payload", 2.0, "heldout-0", "rest", 0)] == Outcome(0.2, 5.0, False)
    diverged = found[("r", "3", "sensor_delay", 2e-3, "heldout-1", "rest", 0)]
    assert diverged.error == math.inf and math.isnan(diverged.reversals) and diverged.diverged


def test_level_scores_are_the_share_that_succeed_and_the_error_quartiles():
    levels = level_scores(outcomes(synthetic_rows(synthetic_table())))
    assert levels[("a", "payload", 1.0)] == battery.LevelScore(1.0, 1e-3, 1e-3, 1e-3, 2)
    # r at payload 1: runs 1, 2, 3 hold it, run 0 does not; 8 episodes, errors 2 x 0.2 and 6 x 1e-3
    r = levels[("r", "payload", 1.0)]
    assert (r.success, r.episodes, r.median, r.q1, r.q3) == (0.75, 8, 1e-3, 1e-3, 1e-3)
    # at payload 2 runs 2 and 3 hold it: errors 4 x 1e-3, 4 x 0.2; the quartiles are the 2nd, 4th, 6th
    r = levels[("r", "payload", 2.0)]
    assert (r.success, r.median, r.q1, r.q3) == (0.5, 1e-3, 1e-3, 0.2)
    # one diverged episode of eight: its infinite error is an order statistic, not a NaN
    d = levels[("r", "sensor_delay", 2e-3)]
    assert (d.success, d.median, d.q3) == (7 / 8, 1e-3, 1e-3)
    assert np.quantile([1e-3] * 7 + [math.inf], 1.0, method="inverted_cdf") == math.inf


def test_the_robustness_score_is_the_normalised_area_under_the_success_curve():
    assert robustness_score([1.0, 1.0, 1.0]) == 1.0 and robustness_score([0.0, 0.0]) == 0.0
    assert robustness_score([1.0, 1.0, 0.0]) == 0.75  # (0.5 + 1 + 0.5 + 0) / 2 ... trapezoids of 1 and 0.5
    assert robustness_score([1.0, 0.5, 0.0, 0.0, 0.0]) == pytest.approx((0.75 + 0.25) / 4)
    with pytest.raises(ValueError, match="two or more levels"):
        robustness_score([1.0])


def test_scores_per_axis_and_overall_with_the_rl_labels_iqm_and_interval():
    scores = robustness_scores(outcomes(synthetic_rows(synthetic_table())), TINY, reps=200)
    assert scores[("a", "payload")] == battery.Score(0.75, 0.75, 0.75, 1)
    assert scores[("a", "sensor_delay")].value == 1.0 and scores[("a", OVERALL)].value == 0.875
    # the runs of r on payload score 0.25, 0.75, 1, 1: the IQM drops the lowest and the highest quarter
    payload = scores[("r", "payload")]
    assert payload.runs == 4 and payload.value == pytest.approx((0.75 + 1.0) / 2)
    assert 0.25 <= payload.low <= payload.value <= payload.high <= 1.0
    delay = scores[("r", "sensor_delay")]  # run 3 fails one of the last level's two references: 1 - 0.25 / 2
    assert delay.value == pytest.approx(1.0)  # IQM of 1, 1, 1, 0.875: the middle two are 1
    overall = scores[("r", OVERALL)]  # per run: mean of (0.25, 1), (0.75, 1), (1, 1), (1, 0.875)
    assert overall.value == pytest.approx((0.875 + 0.9375) / 2)
    again = robustness_scores(outcomes(synthetic_rows(synthetic_table())), TINY, reps=200)
    assert again == scores  # seeded: the same rows give the same numbers


def test_scores_name_a_missing_level():
    table = synthetic_table()
    del table[("a", "", "payload", 2.0, "heldout-0")], table[("a", "", "payload", 2.0, "heldout-1")]
    with pytest.raises(ValueError, match=r"agent 'a' \(run ''\) has no episodes of axis 'payload' at level\(s\) \[2.0\]"):
        robustness_scores(outcomes(synthetic_rows(table)), TINY, reps=10)


def test_the_rows_repeat_the_nominal_episode_for_each_axis():
    jobs = battery_episodes(["pd"], {}, TINY, references=1, starts=("rest",), seeds=[0])
    rows = [
        [
            ("pd", "paper-disturbed", "rest", 0, 1, "rms_error_after_1s", 0.5, ""),
            ("pd", "paper-disturbed", "rest", 0, 1, "iae", 1.0, ""),
        ]
        for _ in jobs
    ]
    out = battery_rows(jobs, rows)  # iae is not one of the battery's metrics
    assert out[:2] == [
        ("pd", "heldout-0", "rest", 0, 1, "rms_error_after_1s", 0.5, "", "payload", 0.0),
        ("pd", "heldout-0", "rest", 0, 1, "rms_error_after_1s", 0.5, "", "sensor_delay", 0.0),
    ]
    assert len(out) == 2 + 2 + 2


# --- the CLI -----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def evaluate():
    spec = importlib.util.spec_from_file_location("evaluate", ROOT / "baselines" / "evaluate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_battery_writes_results_robustness_only_and_refuses_a_partial_set_there(evaluate, monkeypatch, capsys):
    written, ran = [], []
    monkeypatch.setattr(cli, "run_battery", lambda jobs, **kw: ran.append(jobs) or [])
    monkeypatch.setattr(cli, "run_episodes", lambda *a, **kw: ([], {}))
    monkeypatch.setattr(cli, "output_files", lambda *a: {})
    import sarf_gym.reporting.robustness as robustness

    monkeypatch.setattr(robustness, "battery_files", lambda *a: {})
    monkeypatch.setattr(report, "write_outputs", lambda out, files: written.append(Path(out)))
    assert evaluate.main(["--battery"]) == 0 and evaluate.main(["--battery", "--workers", "1"]) == 0
    assert evaluate.main(["--battery", "--quick", "--out", "/tmp/quick-look"]) == 0
    assert evaluate.main(["--battery", "--quick", "--references", "2", "--out", "/tmp/quick-look"]) == 0
    assert written == [ROOT / "results" / "robustness"] * 2 + [Path("/tmp/quick-look")] * 2
    assert {job.episode.reference for job in ran[3]} == {0, 1} and {job.episode.reference for job in ran[2]} == {0}
    default_agents = {job.episode.agent for job in ran[0]}
    assert set(battery.DEFAULT_SIZE.classical) <= default_agents and {job.episode.agent for job in ran[2]} == {
        "smc-dob",
        "fuzzy-vsc-nominal-kd",
        "pd",
    }
    refused = {
        ("--battery", "--quick"): "with --quick the run writes part of the result set",
        ("--battery", "--agents", "pd"): "with --agents the run writes part",
        ("--battery", "--axes", "payload"): "with --axes the run writes part",
        ("--battery", "--references", "20"): "with --references the run writes part",
        ("--battery", "--references", "0", "--out", "/tmp/x"): "--references",
        ("--references", "2", "--out", "/tmp/x"): "--references needs --battery",
        ("--battery", "--out", str(ROOT / "results")): "never results/: that is the main job's set",
        ("--battery", "--scenarios", "paper-nominal"): "--scenarios is the main job's",
        ("--battery", "--axes", "payload", "moon", "--out", "/tmp/x"): "unknown axis 'moon'",
        ("--battery", "--axes", "payload", "payload", "--out", "/tmp/x"): "--axes",
        ("--quick", "--out", "/tmp/x"): "--quick needs --battery",
        ("--axes", "payload", "--out", "/tmp/x"): "--axes needs --battery",
        ("--out", str(ROOT / "results" / "robustness")): "is the robustness battery's set",
    }
    for argv, message in refused.items():
        with pytest.raises(SystemExit) as exit_info:
            evaluate.main(list(argv))
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err, argv
    assert len(written) == 4


def test_a_main_job_commit_keeps_the_nested_battery_set(tmp_path):
    out = tmp_path / "results"
    report.write_outputs(out / "robustness", {"metrics.csv": b"battery", "figures/overview.png": b"png"})
    assert report.output_problem(out) is None
    report.write_outputs(out, {"metrics.csv": b"main", "summary.md": b"main"})
    assert (out / "metrics.csv").read_bytes() == b"main"
    assert (out / "robustness" / "metrics.csv").read_bytes() == b"battery"
    assert (out / "robustness" / "figures" / "overview.png").read_bytes() == b"png"
    report.write_outputs(out / "robustness", {"metrics.csv": b"battery 2"})
    assert (out / "metrics.csv").read_bytes() == b"main" and sorted(p.name for p in (out / "robustness").iterdir()) == [
        "metrics.csv"
    ]


@pytest.mark.integration
def test_a_tiny_battery_writes_its_set_the_same_on_one_worker_or_two(tmp_path):
    """--quick-like, smaller still: two axes, one agent, one start; the rows do not depend on the workers."""
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        argv = ["--battery", "--quick", "--agents", "pd", "smc-dob", "--axes", "payload", "sensor_delay"]
        argv += ["--starts", "reference", "--workers", str(workers), "--out", str(out)]
        assert cli.main(argv) == 0
        outs[workers] = out
    with open(outs[1] / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == [*report.CSV_COLUMNS, "axis", "level"]
    assert {r["axis"] for r in rows} == {"payload", "sensor_delay"} and {r["scenario"] for r in rows} == {"heldout-0"}
    assert len({(r["agent"], r["axis"], r["level"]) for r in rows}) == 2 * 10
    assert {p.name for p in (outs[1] / "figures").iterdir()} == {"overview.png", "payload.png", "sensor_delay.png"}
    summary = (outs[1] / "summary.md").read_text()
    assert "| smc-dob | 1.00 | 1.00 | **1.00** |" in summary or "| smc-dob |" in summary
    assert {r["metric"] for r in rows} == set(battery.BATTERY_METRICS)
    for name in ("metrics.csv", "summary.md"):  # no timing metric: the same bytes (the command line aside)
        texts = [(outs[w] / name).read_text().replace(str(outs[w]), "OUT").replace(f"--workers {w}", "") for w in (1, 2)]
        assert texts[0] == texts[1], name
