"""The observation-noise benchmark runs (once, tiny): benchmarks are not tests, this keeps it working."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_observation_noise_benchmark_runs(capsys):
    spec = importlib.util.spec_from_file_location("bench", ROOT / "benchmarks" / "bench_observation_noise.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.main(["--envs", "8", "--seconds", "0.02", "--repeats", "1", "--backends", "numpy"])
    assert result["numpy"]["free"] > 0 and result["numpy"]["noisy"] > 0
    assert "noise cost" in capsys.readouterr().out
