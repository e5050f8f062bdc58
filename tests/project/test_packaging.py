"""The package's public edges: optional dependencies imported where used, and the installed commands."""

import subprocess
import sys
import venv
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]

CORE_MODULES = [
    "sarf_gym",
    "sarf_gym.envs.scara_rrp",
    "sarf_gym.envs.scara_rrp_vector",
    "sarf_gym.agents",
    "sarf_gym.evaluation",
    "sarf_gym.evaluation.cli",
    "sarf_gym.rl.wrappers",
]


def test_the_core_package_imports_neither_sb3_nor_torch_nor_matplotlib_nor_ray():
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in CORE_MODULES)
        + "heavy = sorted(m for m in ('stable_baselines3', 'torch', 'matplotlib', 'ray', 'pygame') if m in sys.modules)\n"
        + "print(','.join(heavy))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == ""


def test_the_figures_use_no_pyplot_and_select_no_backend():
    code = (
        "import sys, matplotlib\nmatplotlib.use = None  # any call at import would fail\n"
        "import sarf_gym.reporting.figures\nprint('matplotlib.pyplot' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


def test_a_missing_optional_dependency_names_the_pip_command(monkeypatch):
    from gymnasium.error import DependencyNotInstalled

    from sarf_gym._utils.optional import require

    with pytest.raises(DependencyNotInstalled, match=r"pip install 'sarf-gym\[rl\]'"):
        require("no_such_module_for_sarf", "rl", "Training")


@pytest.mark.slow(sample=True)
def test_a_built_wheel_runs_the_benchmark_and_the_training(tmp_path):
    """Build the wheel, install it (with its pinned dependencies) into a fresh venv, run the commands."""
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", str(tmp_path / "dist"), str(ROOT)], check=True, capture_output=True
    )
    (wheel,) = (tmp_path / "dist").glob("sarf_gym-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bin_dir = env_dir / "bin"
    subprocess.run(
        [str(bin_dir / "pip"), "install", "-q", "-c", str(ROOT / "constraints.txt"), f"{wheel}[rl]"],
        check=True,
        capture_output=True,
    )
    work = tmp_path / "work"
    work.mkdir()
    for command in ("sarf-evaluate", "sarf-train", "sarf-bench"):
        result = subprocess.run([str(bin_dir / command), "--help"], cwd=work, capture_output=True, text=True)
        assert result.returncode == 0 and "usage:" in result.stdout
    result = subprocess.run(
        [str(bin_dir / "python"), "-m", "sarf_gym.benchmarks.env_step", "--steps", "200", "--repeats", "1"],
        cwd=work,
        capture_output=True,
        text=True,
        check=True,
    )
    assert "ratio ScaraRRP-v0 / Pendulum-v1" in result.stdout
    subprocess.run(
        [str(bin_dir / "sarf-train"), "--algo", "ppo", "--timesteps", "64", "--eval-freq", "1000000", "--no-progress-bar"],
        cwd=work,
        check=True,
        capture_output=True,
    )
    assert (work / "agents" / "models" / "ppo" / "paper-disturbed" / "seed0" / "metadata.json").is_file()
    subprocess.run(
        [
            str(bin_dir / "sarf-evaluate"),
            "--agents",
            "pd",
            "ppo",
            "--scenarios",
            "paper-nominal",
            "--starts",
            "reference",
            "--no-figures",
        ],
        cwd=work,
        check=True,
        capture_output=True,
    )
    text = (work / "results" / "summary.md").read_text()
    assert "| pd |" in text and "| ppo |" in text
