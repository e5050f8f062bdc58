"""Benchmarks are not tests: this only runs each once with a tiny size so that they keep working."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_env_step_benchmark_runs(capsys):
    result = load("bench_env_step").main(["--steps", "200", "--repeats", "1"])
    assert result["scara"] > 0 and result["pendulum"] > 0
    assert "ratio" in capsys.readouterr().out


def test_baseline_benchmark_runs(capsys):
    result = load("bench_baseline").main(["--repeats", "1", "--horizon", "0.2"])
    assert result["wall"] > 0 and result["networks_us"] > 0
    assert "faster than real time" in capsys.readouterr().out


def test_vector_env_benchmark_runs(capsys):
    result = load("bench_vector_env").main(["--sizes", "1", "8", "--sync-max", "4", "--seconds", "0.05",
                                            "--ppo-envs", "2", "--ppo-steps", "64"])
    assert set(result["batched"]) == {1, 8} and result["ppo"]["batched"] > 0
    assert "SyncVectorEnv" in capsys.readouterr().out


def test_run_all_writes_the_benchmark_table(tmp_path, monkeypatch):
    out = tmp_path / "README.md"
    run_all = load("run_all")
    states = iter([("at-start", True), ("at-end", False)])  # the commit is read before the benchmarks run
    monkeypatch.setattr(run_all, "git_commit", lambda root: next(states))
    run_all.main(["--quick", "--out", str(out)])
    text = out.read_text()
    assert "| single env `env.unwrapped.step` |" in text and "Pendulum-v1" in text and "real time" in text
    assert "commit at-start (with uncommitted changes); machine:" in text


def test_sb3_fps_benchmark_runs(capsys):
    result = load("bench_sb3_fps").main(["--steps", "200", "--algos", "ppo", "td3"])
    assert result["ppo"]["scara"] > 0 and result["td3"]["pendulum"] > 0
