"""The probe scripts of ``experiments/`` run, each on a small size (the commands of ``docs/tried.md`` at their
full size take minutes to an hour), and their one-seed training configs pass every check ``sarf-train`` makes
before it trains. Each script runs as its command does, in a fresh process from the checkout's root, so that
its relative paths (``agents/models``, ``results/metrics.csv``) and imports are the ones a user gets."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"
PPO = "agents/retired/ppo-tracking/randomised/seed0"
WIDE = "agents/retired/ppo-tracking-wide/randomised/seed0"

#: script -> (arguments of the small run, a line fragment its output must hold: the finding it measures)
SMOKE = {
    "rl/curve.py": ([PPO], "450000"),
    "classical/heldout_holds.py": (
        ["smc-integral", "--references", "0", "--starts", "rest"],
        "| 0 | rest | 1.22e-05 |",
    ),
    "rl/reach_from_rest.py": ([PPO], "rest max|e| per 0.5 s window"),
    "rl/heldout_median.py": (
        ["ppo-tracking", "--references", "1", "--trained-seeds", "1", "--models", "agents/retired"],
        "ppo-tracking from rest: held-out median",
    ),
    "rl/policy_diagnosis.py": (["agents/retired/sac-tracking/randomised/seed0"], "loop gain"),
    "wide/where_reversals.py": ([WIDE], "joint 2 rev/s"),
    "wide/swings.py": ([WIDE, "--scenarios", "multi-sine"], "median swing at a reversal"),
    "wide/loop_gain.py": ([WIDE], "median spectral radius of M^-1 J"),
    "wide/aims.py": (["results/metrics.csv", "ppo-tracking-64envs"], "missed: none"),
    "wide/acceleration_pd.py": (["--smoke"], "| none | 25.1 | 400 | 40 |"),
    "residual/probe.py": (
        ["--agents", "smc-sat", "agents/retired/ppo-residual-smc-sat/randomised/seed0", "--starts", "reference"],
        "| ppo-residual-smc-sat | 0 | paper-disturbed | reference |",
    ),
    "residual/offset_check.py": (["smc-dob", "smc-sat"], "smc-dob {0.0: '2.89e-06', 0.01: '2.89e-06', 0.05: '2.89e-06'}"),
    "scale/act_share.py": (["results/metrics.csv"], "core-s of act"),
    "scale/compare_timing.py": (["results/metrics.csv", "results/metrics.csv"], "changed 0"),
    "scale/compile_cost.py": (["--agents", "pd", "--label", "ppo-tracking"], "ppo-tracking: first episode"),
    "scale/act_profile.py": (["pd", "--top", "5"], "us a step"),
    "scale/blas_dot.py": (["--samples", "500"], "3x4 @ 4: 500 random products, numba np.dot differs from numpy's @ in 0"),
    "scale/episode_split.py": (["--labels", "ppo-tracking"], "core-s, act"),
    "scale/replay_act.py": (["--labels", "ppo-tracking", "--reps", "1"], "replayed actions equal: True"),
    "scale/row_invariance.py": (["--rows", "10"], "mv output layer: rows differing from F.linear alone   0%"),
    "scale/batched_decisions.py": (["2", "--labels", "ppo-tracking"], "differing   0%"),
    "scale/stacked_policies.py": (["--labels", "ppo-tracking", "--seeds-per-label", "2"], "rows differing 0%"),
    "scale/batched_main_job.py": (
        [
            "--workers",
            "1",
            "--",
            "--agents",
            "pd",
            "ppo-tracking",
            "--models",
            "agents/retired",
            "--scenarios",
            "paper-nominal",
            "--no-figures",
        ],
        "rows equal but for compute_time_per_step_us: True",
    ),
    "scale/stacked_forms.py": (["--labels", "ppo-tracking", "--rows", "4"], "bmm+addmv 0%"),
    "scale/shared_decisions.py": (["ppo-tracking", "--reps", "1", "--episodes", "2"], "every array equal: True"),
    "scale/lockstep.py": (["--agents", "pd", "smc-sat", "--reps", "1"], "every trajectory array equal"),
    "sensitivity/last_bit.py": (
        ["--agents", "rbf-fuzzy-vsc", "--scenarios", "paper-disturbed", "--starts", "reference"],
        "rbf-fuzzy-vsc",
    ),
}


def run(script: str, *args: str, timeout: float = 120) -> str:
    """The script's output, run as ``python experiments/SCRIPT ARGS`` from the checkout's root."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    result = subprocess.run(
        [sys.executable, str(EXPERIMENTS / script), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_every_script_has_a_smoke_run():
    scripts = {str(p.relative_to(EXPERIMENTS)) for p in EXPERIMENTS.rglob("*.py")}
    assert scripts - {"contract/ab_env_step.py", "scale/act_bits.py"} == set(SMOKE)


@pytest.mark.parametrize("script", sorted(SMOKE))
def test_script_runs_on_a_small_size(script):
    pytest.importorskip("stable_baselines3")  # the trained agents' scripts need the rl extra
    args, expected = SMOKE[script]
    out = run(script, *args)
    assert expected in out, out


def test_act_bits_records_and_compares(tmp_path):
    out = tmp_path / "bits.npz"
    assert "4 records" in run("scale/act_bits.py", str(out), "--smoke")
    assert "differ: none" in run("scale/act_bits.py", "--compare", str(out), str(out))


def test_ab_env_step_times_another_revision_beside_this_one():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout (it loads another revision's env module)")
    out = run("contract/ab_env_step.py", "HEAD", "--blocks", "2", "--steps", "200")
    assert "ratio Pendulum-v1 / env" in out and out.count("us/step") == 3, out


YAMLS = sorted(str(p.relative_to(ROOT)) for p in EXPERIMENTS.rglob("*.yml"))


@pytest.mark.parametrize("path", YAMLS)
def test_probe_config_passes_sarf_train_checks(path, tmp_path):
    pytest.importorskip("stable_baselines3")
    from sarf_gym.rl.training import check_training

    text = (ROOT / path).read_text()
    assert text.startswith("# Probe (docs/tried.md#tried-") and f"--hyperparams {path} " in text
    algo = Path(path).name.split("-")[0]
    check_training(algo, None, None, None, 0.2, tmp_path, True, None, ROOT, str(ROOT / path))
