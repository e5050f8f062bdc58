"""baselines/evaluate.py: output files and formats, clear errors, atomic writes; and the rollout."""

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.evaluation import EVAL_SCENARIOS, make_eval_env, rollout

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def evaluate():
    spec = importlib.util.spec_from_file_location("evaluate", ROOT / "baselines" / "evaluate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_small_run_writes_long_form_csv_summary_table2_and_figures(evaluate, tmp_path):
    out = tmp_path / "res"
    code = evaluate.main(["--agents", "rbf-fuzzy-vsc", "smc-sat", "--scenarios", "paper-nominal", "paper-disturbed",
                          "--starts", "reference", "--out", str(out)])
    assert code == 0
    with open(out / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["agent", "scenario", "start", "seed", "joint", "metric", "value", "train_seed"]
    assert {r["agent"] for r in rows} == {"rbf-fuzzy-vsc", "smc-sat"}
    assert {r["joint"] for r in rows} == {"1", "2", "3"}
    value = [float(r["value"]) for r in rows if r["agent"] == "rbf-fuzzy-vsc" and r["scenario"] == "paper-disturbed"
             and r["metric"] == "rms_error_after_1s"]
    assert len(value) == 3 and max(value) <= 2e-3
    assert "| rbf-fuzzy-vsc |" in (out / "summary.md").read_text()
    assert "M a priori" in (out / "table2.md").read_text()
    pngs = {p.name for p in (out / "figures").glob("*.png")}
    assert "paper-disturbed_reference_torques.png" in pngs and "compare_paper-disturbed_reference_error.png" in pngs
    assert not list(out.glob(".staging-*"))


def test_a_registered_agent_joins_the_benchmark(evaluate, tmp_path, monkeypatch):
    """The recipe of baselines/README.md: register a factory, then call evaluate.main."""
    from sarf_gym.agents.classical import PDAgent

    monkeypatch.setattr(agents, "_REGISTRY", dict(agents._REGISTRY))  # undone after the test
    agents.register("my-pd", lambda env, **kw: PDAgent(env, k_p=100.0, **kw))
    out = tmp_path / "res"
    assert evaluate.main(["--agents", "my-pd", "pd", "--scenarios", "paper-nominal", "--starts", "reference",
                          "--no-figures", "--out", str(out)]) == 0
    with open(out / "metrics.csv") as f:
        rms = {r["agent"]: float(r["value"]) for r in csv.DictReader(f)
               if r["metric"] == "rms_error_after_1s" and r["joint"] == "1"}
    assert set(rms) == {"my-pd", "pd"} and rms["my-pd"] != rms["pd"]  # it ran, with its own gains


def test_outputs_name_the_commit_read_before_the_run(evaluate, tmp_path, monkeypatch):
    states = iter([("at-start", True), ("at-end", False)])
    monkeypatch.setattr(evaluate, "git_commit", lambda root: next(states))
    out = tmp_path / "res"
    assert evaluate.main(["--agents", "pd", "--scenarios", "paper-nominal", "--starts", "reference",
                          "--no-figures", "--out", str(out)]) == 0
    assert "commit at-start (with uncommitted changes); machine:" in (out / "summary.md").read_text()


def test_unknown_names_are_clear_errors(evaluate, capsys):
    with pytest.raises(SystemExit):
        evaluate.main(["--agents", "nope"])
    assert "unknown agent 'nope'; known agents: rbf-fuzzy-vsc" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        evaluate.main(["--scenarios", "moon"])
    assert "unknown scenario 'moon'; known scenarios: paper-nominal" in capsys.readouterr().err


def test_a_crash_while_writing_leaves_the_previous_results(evaluate, tmp_path, monkeypatch):
    out = tmp_path / "res"
    evaluate.write_outputs(out, {"metrics.csv": b"old", "summary.md": b"old"})
    real = Path.write_bytes
    calls = []

    def failing(self, data):
        calls.append(self)
        if len(calls) == 2:
            raise OSError("disk full")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", failing)
    with pytest.raises(OSError, match="disk full"):
        evaluate.write_outputs(out, {"metrics.csv": b"new", "summary.md": b"new"})
    assert (out / "metrics.csv").read_bytes() == b"old" and (out / "summary.md").read_bytes() == b"old"
    assert not list(out.glob(".staging-*"))


def test_every_eval_scenario_builds_and_rolls_out(tmp_path):
    for scenario in EVAL_SCENARIOS:
        env = make_eval_env(scenario, 0, "rest", horizon=0.05, max_episode_steps=50)
        traj = rollout(env, agents.make("pd", env), 0)
        assert traj.steps == 50 and traj.q.shape == (51, 3) and traj.torque.shape == (50, 3)
        assert np.all(np.isfinite(traj.q))
    with pytest.raises(ValueError, match="unknown scenario"):
        make_eval_env("mars", 0)


def test_confidence_interval_is_student_t(evaluate):
    mean, half = evaluate.mean_and_ci([1.0, 2.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(4.302652729911275 / np.sqrt(3))
    assert evaluate.mean_and_ci([5.0]) == (5.0, 0.0)
