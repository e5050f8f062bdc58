"""The docs' "Your own agent against the baseline" (``docs/own-agent.md``): each of its three recipes runs as
written there, and so does the README's short version.

The code blocks are read from the page and the README, so they cannot drift from what works. The scripts run in
a fresh interpreter (as a user runs them), in a temporary directory; the shell recipe runs through the
commands' own ``main`` with test-only arguments appended that keep it small (a short training, no
figures), never changing the README's own arguments.
"""

import csv
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import sarf_gym  # noqa: F401

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]


def fenced_blocks(path: Path, heading: str) -> list[tuple[str, str]]:
    """``(language, code)`` of each fenced block of the section ``heading`` (a level-2 heading) of ``path``."""
    text = path.read_text()
    section = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```(\w*)\n(.*?)```", section, re.S)


def section_blocks() -> list[tuple[str, str]]:
    """The three recipes of the docs page, in order."""
    return fenced_blocks(ROOT / "docs" / "own-agent.md", "Three ways in")


def run_script(code: str, cwd: Path) -> None:
    script = cwd / "mine.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]


def result_agents(out: Path) -> set[str]:
    with open(out / "metrics.csv") as f:
        return {row["agent"] for row in csv.DictReader(f)}


def rms_after_1s(out: Path, agent: str) -> list[float]:
    with open(out / "metrics.csv") as f:
        return [
            float(row["value"]) for row in csv.DictReader(f) if row["agent"] == agent and row["metric"] == "rms_error_after_1s"
        ]


def test_the_section_has_two_scripts_and_one_shell_recipe():
    assert [language for language, _ in section_blocks()] == ["python", "", "python"]


def test_a_registered_controller_runs_in_the_benchmark_beside_the_baseline(tmp_path):
    (_, code), *_ = section_blocks()
    run_script(code, tmp_path)  # the default --workers: the class reaches the worker processes
    out = tmp_path / "my-results"
    assert result_agents(out) == {"stiff-pd", "pd", "rbf-fuzzy-vsc"}
    assert "| stiff-pd |" in (out / "summary.md").read_text()
    stiff, pd = rms_after_1s(out, "stiff-pd"), rms_after_1s(out, "pd")
    assert len(stiff) == 6 and all(s < p for s, p in zip(stiff, pd))  # 3 joints x 2 starts; stiffer tracks closer


def test_the_readme_agent_runs_in_the_benchmark_beside_the_baseline(tmp_path):
    ((language, code),) = fenced_blocks(ROOT / "README.md", "Your own agent against the baseline")
    assert language == "python"
    run_script(code, tmp_path)
    assert result_agents(tmp_path / "my-results") == {"stiff-pd", "pd", "rbf-fuzzy-vsc"}


def test_a_policy_trained_elsewhere_runs_in_the_benchmark(tmp_path):
    from stable_baselines3 import PPO

    PPO("MlpPolicy", gym.make("ScaraRRP-v0"), n_steps=64, batch_size=64, seed=0, device="cpu").learn(64).save(
        tmp_path / "my_ppo.zip"
    )
    *_, (_, code) = section_blocks()
    run_script(code, tmp_path)
    assert result_agents(tmp_path / "my-results") == {"my-ppo-zip", "pd"}


@pytest.mark.slow(sample=True)
def test_an_rl_agent_trained_from_a_copied_yaml_is_found_by_its_label(tmp_path, monkeypatch):
    from sarf_gym.evaluation import cli
    from sarf_gym.rl import training

    copy, train, evaluate = [shlex.split(line) for line in section_blocks()[1][1].splitlines()]
    assert copy[0] == "cp" and train[:2] == ["python", "agents/train.py"] and evaluate[:2] == ["python", "baselines/evaluate.py"]
    monkeypatch.chdir(tmp_path)
    shutil.copy(ROOT / copy[1], copy[2])
    models = tmp_path / "models"
    assert (
        training.main(
            train[2:] + ["--timesteps", "256", "--eval-freq", str(10**9), "--no-progress-bar", "--out", str(models)],
            root=tmp_path,
        )
        == 0
    )
    committed = ROOT / "agents" / "retired" / "ppo-tracking-wide" / "randomised" / "seed0"
    shutil.copytree(committed, models / "ppo-tracking-wide" / "randomised" / "seed0")
    assert cli.main(evaluate[2:] + ["--models", str(models), "--no-figures", "--workers", "1"], root=tmp_path) == 0
    assert result_agents(tmp_path / "my-results") == {"my-ppo", "ppo-tracking-wide", "rbf-fuzzy-vsc"}
