"""Ray: the benchmark's episodes as Ray tasks, and the training sweeps as Ray Tune trials (sarf_gym.rl.cluster,
sarf_gym.rl.sweep).

Every test that starts Ray runs ``tests/rl/ray_scenarios.py`` inside a network namespace that has only ``lo``
(``unshare -n``, as root: CI runs as root), with a local Ray on 127.0.0.1, 2 CPUs and no dashboard, so
that nothing it starts can listen on or reach another address. Where ``unshare`` is not allowed they skip.
"""

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sarf_gym.rl.cluster import check_address
from sarf_gym.rl.sweep import SweepSpec, grid_trials, parse_hyperparams, parse_variant, sweep_name

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "tests" / "rl" / "ray_scenarios.py"


def _namespace_available() -> str | None:
    """None if ``unshare -n`` with ``lo`` up works here, else why not."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip is not installed"
    probe = subprocess.run(["unshare", "-n", "sh", "-c", "ip link set lo up"], capture_output=True, text=True)
    if probe.returncode != 0:
        return f"cannot make a network namespace (unshare -n needs root): {probe.stderr.strip()}"
    return None


NO_NAMESPACE = _namespace_available()
needs_namespace = pytest.mark.skipif(
    NO_NAMESPACE is not None, reason=f"Ray tests run only in a loopback-only network namespace: {NO_NAMESPACE}"
)


def in_namespace(mode: str, path: Path, timeout: float = 400) -> dict:
    """Run a scenario of tests/rl/ray_scenarios.py in a network namespace with only ``lo``; its JSON line."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(RAY_USAGE_STATS_ENABLED="0", PYTHONUNBUFFERED="1")
    command = f"ip link set lo up && exec {sys.executable} {SCENARIOS} {mode} {path}"
    proc = subprocess.run(
        ["unshare", "-n", "sh", "-c", command], capture_output=True, text=True, env=env, timeout=timeout, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-6000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def read_rows(path: Path):
    with open(path) as f:
        return [r for r in csv.DictReader(f)]


def load_agent(path: Path):
    from sarf_gym.evaluation import make_eval_env
    from sarf_gym.rl.sb3_agent import SB3Agent

    return SB3Agent.load(path, env=make_eval_env("paper-disturbed"))


# --- without Ray -----------------------------------------------------------------------------------------


def test_ray_is_not_imported_by_the_core_the_env_or_the_plain_benchmark(tmp_path):
    code = f"""
import sys
import gymnasium as gym
import sarf_gym
from sarf_gym.evaluation import cli
env = gym.make("ScaraRRP-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
cli.main(["--agents", "pd", "smc-sat", "--scenarios", "paper-nominal", "--starts", "reference", "--no-figures",
          "--workers", "2", "--out", {str(tmp_path / "out")!r}], root={str(tmp_path)!r})
import sarf_gym.rl.cluster  # the glue module itself imports Ray only when used
print("imported:", ",".join(sorted(m for m in ("ray", "optuna") if m in sys.modules)))
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip().splitlines()[-1] == "imported:"
    assert (tmp_path / "out" / "metrics.csv").is_file()


def test_the_sweep_commands_run():
    for command in (
        [sys.executable, str(ROOT / "agents" / "sweep.py"), "--help"],
        [str(Path(sys.executable).parent / "sarf-sweep"), "grid", "--help"],
    ):
        result = subprocess.run(command, capture_output=True, text=True)
        assert result.returncode == 0 and "usage:" in result.stdout, result.stderr
    result = subprocess.run(
        [sys.executable, str(ROOT / "agents" / "sweep.py"), "grid", "--labels", "x:epochs=2"], capture_output=True, text=True
    )
    assert result.returncode != 0 and "label option 'epochs=2' in 'x:epochs=2'" in result.stderr


def test_ray_addresses_are_checked_before_anything_starts():
    for good in ("local", "auto", "ray://10.0.0.5:10001", "head-node:6379", "127.0.0.1:6379"):
        assert check_address(good) == good
    for bad in ("", "ray://", "http://x:1", "host", "host:port", "auto "):
        with pytest.raises(ValueError, match=f"invalid Ray address {bad!r}: use 'auto', 'ray://host:port'"):
            check_address(bad)


def test_bad_ray_address_and_workers_are_clear_cli_errors(capsys):
    from sarf_gym.evaluation import cli

    with pytest.raises(SystemExit):
        cli.main(["--ray", "nowhere", "--agents", "pd"], root=ROOT)
    assert "invalid Ray address 'nowhere'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["--workers", "0", "--agents", "pd"], root=ROOT)
    assert "--workers: must be an integer >= 1, got 0" in capsys.readouterr().err


def test_grid_is_algorithm_by_seed_by_scenario_by_label():
    variants = [parse_variant("{algo}"), parse_variant("{algo}-long:timesteps=1000,batched=true")]
    trials = grid_trials(["ppo", "sac"], [0, 1], ["paper-disturbed", "payload"], variants)
    assert len(trials) == 2 * 2 * 2 * 2
    assert {t["label"] for t in trials} == {"ppo", "ppo-long", "sac", "sac-long"}
    long = [t for t in trials if t["label"] == "sac-long"]
    assert all(t["options"] == {"timesteps": 1000, "batched": True} for t in long) and len(long) == 4
    with pytest.raises(ValueError, match="label option 'epochs=3' in 'x:epochs=3': use key=value with key in"):
        parse_variant("x:epochs=3")
    with pytest.raises(ValueError, match="'ten' is not a valid timesteps"):
        parse_variant("x:timesteps=ten")
    assert parse_hyperparams(["learning_rate:0.001", "n_epochs:3"]) == {"learning_rate": 0.001, "n_epochs": 3}
    with pytest.raises(ValueError, match="use key:value"):
        parse_hyperparams(["learning_rate=0.001"])


def test_the_budget_counts_trials_and_steps_and_the_name_follows_the_definition():
    trials = grid_trials(["ppo", "td3"], [0, 1, 2], ["paper-disturbed"], [parse_variant("{algo}:timesteps=500")])
    grid = SweepSpec("grid", trials)
    assert grid.budget() == {"ppo": {"trials": 3, "agent_steps": 1500}, "td3": {"trials": 3, "agent_steps": 1500}}
    template = [{"algo": "sac", "seed": 0, "scenario": "paper-disturbed", "label": "sac-search", "options": {}}]
    search = SweepSpec("search", template, num_samples=8)
    assert search.budget() == {"sac": {"trials": 8, "agent_steps": 8 * 100_000}}  # sac.yml's n_timesteps
    assert sweep_name(grid) == sweep_name(
        SweepSpec("grid", grid_trials(["ppo", "td3"], [0, 1, 2], ["paper-disturbed"], [parse_variant("{algo}:timesteps=500")]))
    )
    assert sweep_name(grid) != sweep_name(SweepSpec("grid", trials[:-1]))


def test_a_sweep_refuses_a_label_that_holds_another_algorithm_before_starting(tmp_path):
    from sarf_gym.rl.sweep import run_sweep

    seed_dir = tmp_path / "models" / "mine" / "paper-disturbed" / "seed0"
    seed_dir.mkdir(parents=True)
    (seed_dir / "metadata.json").write_text(json.dumps({"algo": "sac"}))
    spec = SweepSpec("grid", grid_trials(["ppo"], [0], ["paper-disturbed"], [parse_variant("mine")]))
    with pytest.raises(ValueError, match="label 'mine' already holds sac agents"):
        run_sweep(spec, root=tmp_path, out=tmp_path / "models", storage=tmp_path / "storage", address="nowhere:1")
    assert not (tmp_path / "storage").exists()


def test_a_sweep_name_resumes_only_the_sweep_it_was_given_to(tmp_path):
    from sarf_gym.rl.sweep import _claim

    first = SweepSpec("grid", grid_trials(["ppo"], [0, 1], ["paper-disturbed"], [parse_variant("{algo}")]))
    _claim(tmp_path / "mine", first)
    _claim(tmp_path / "mine", first)  # the same command resumes
    other = SweepSpec("grid", grid_trials(["ppo"], [0, 1, 2], ["paper-disturbed"], [parse_variant("{algo}")]))
    with pytest.raises(ValueError, match="sweep 'mine' in .* was started with other trials"):
        _claim(tmp_path / "mine", other)
    # the record lives out of reach of Tune's in-place uploads; a sweep from before keeps its old record
    assert not (tmp_path / "mine" / "sarf_sweep_spec.json").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "sarf_sweep_spec.json").write_text((tmp_path / "mine" / "sarf_sweep" / "spec.json").read_text())
    _claim(tmp_path / "old", first)
    with pytest.raises(ValueError, match=r"was started with other trials \(.*old/sarf_sweep/spec.json\)"):
        _claim(tmp_path / "old", other)


def test_a_trial_config_without_the_sweeps_keys_is_refused_by_name():
    from sarf_gym.rl.sweep import _trial_config

    grid = {"kind": "grid", "trial": {"algo": "ppo", "seed": 0, "scenario": "paper-disturbed", "label": "ppo", "options": {}}}
    assert _trial_config(grid)["algo"] == "ppo"
    # what Ray Tune runs when it gives up restoring and starts a new experiment without a param_space
    with pytest.raises(ValueError, match=r"trial config with keys \[\] lacks \['kind', 'algo', .*Failed to restore"):
        _trial_config({"__trial_info__": object()})


def test_the_results_must_be_the_sweeps_trials():
    from sarf_gym.rl.sweep import _check_results, _trial_config

    trials = grid_trials(["ppo"], [0, 1], ["paper-disturbed"], [parse_variant("{algo}")])
    spec = SweepSpec("grid", trials)
    configs = [_trial_config({"kind": "grid", "trial": trial}) for trial in reversed(trials)]
    _check_results(spec, configs, Path("x"))
    for wrong in (configs[:1], [], configs + configs[:1]):
        with pytest.raises(RuntimeError, match=r"not the sweep's grid of 2 trial\(s\)"):
            _check_results(spec, wrong, Path("x"))
    template = {"algo": "sac", "seed": 0, "scenario": "paper-disturbed", "label": "sac-search", "options": {}}
    search = SweepSpec("search", [template], num_samples=2)
    _check_results(search, [{**template, "kind": "search"}] * 2, Path("x"))
    with pytest.raises(RuntimeError, match="not the sweep's search of 2"):
        _check_results(search, [{**template, "kind": "search", "seed": 1}] * 2, Path("x"))


def test_tunes_state_is_restored_from_its_pin_and_a_torn_one_is_refused(tmp_path):
    from sarf_gym.rl.sweep import PIN, STATE_DIR, _check_tune_state, _pin_tune_state, _unpin_tune_state

    staging, experiment = tmp_path / "staging", tmp_path / "experiment"
    staging.mkdir(), experiment.mkdir()
    config = {"kind": "grid", "trial": {"algo": "ppo", "seed": 0, "scenario": "paper-disturbed", "label": "ppo", "options": {}}}
    state = json.dumps({"trial_data": [[json.dumps({"config": config}), "{}"]]})
    for session, text in (("2026-01-01_00-00-00", "old"), ("2026-01-02_00-00-00", state)):
        (staging / f"experiment_state-{session}.json").write_text(text)
        (staging / f"basic-variant-state-{session}.json").write_bytes(b"\x80\x04N.")  # pickle of None
    (staging / "tuner.pkl").write_bytes(b"not a session file")
    assert not _unpin_tune_state(experiment)  # a sweep from before pinning
    _pin_tune_state(staging, experiment)
    newest = ["basic-variant-state-2026-01-02_00-00-00.json", "experiment_state-2026-01-02_00-00-00.json"]
    for name in newest:  # Tune's upload, cut by a kill
        (experiment / name).write_bytes((staging / name).read_bytes()[:3])
    with pytest.raises(ValueError, match=r"state-2026-01-02_00-00-00.json does not load .*killed"):
        _check_tune_state(experiment)
    assert _unpin_tune_state(experiment)
    assert sorted(p.name for p in experiment.iterdir() if p.is_file()) == newest
    _check_tune_state(experiment)
    (experiment / newest[1]).write_text(json.dumps({"trial_data": [[json.dumps({"config": {}}), "{}"]]}))
    with pytest.raises(ValueError, match=r"does not load \(ValueError: trial config with keys \[\] lacks"):
        _check_tune_state(experiment)
    assert (experiment / STATE_DIR / PIN).is_file()


# --- with Ray, in a loopback-only network namespace --------------------------------------------------------


@needs_namespace
@pytest.mark.slow(sample=True)
def test_an_evaluation_on_ray_equals_the_local_one(tmp_path):
    seen = in_namespace("evaluate", tmp_path)
    assert seen["ray_modules_in_driver"]
    ray_rows, local_rows = read_rows(tmp_path / "ray" / "metrics.csv"), read_rows(tmp_path / "local" / "metrics.csv")
    assert len(ray_rows) == len(local_rows) > 0
    assert {r["agent"] for r in ray_rows} == {"pd", "smc-sat", "ppo-tracking-64envs"}
    for a, b in zip(ray_rows, local_rows):
        if a["metric"] == "compute_time_per_step_us":
            assert float(a["value"]) > 0 and {**a, "value": ""} == {**b, "value": ""}
        else:
            assert a == b


@needs_namespace
@pytest.mark.slow(sample=True)
def test_a_killed_driver_resumes_the_sweep_without_rerunning_finished_trials(tmp_path):
    seen = in_namespace("resume", tmp_path)
    assert seen["second_code"] == 0, seen["log"]
    # the scenario tore Tune's uploaded state (a kill during its upload): the rerun resumes from the pinned copy
    assert {name.split("-")[0] for name in seen["torn"]} >= {"experiment_state", "basic"}, seen["torn"]
    log = (tmp_path / "sweep.log").read_text()
    assert log.count("resuming sweep resume from") == 1
    assert "(Tune's state as pinned at its last save)" in log and "Failed to restore the run state" not in log, log
    # the restored experiment starts with the finished trial TERMINATED (the other may be PENDING or
    # already RUNNING when Tune prints its first status line: that is timing, not the contract)
    resumed = log[log.index("resuming sweep resume from") :]
    assert any("1 TERMINATED" in line for line in resumed.splitlines() if line.startswith("Trial status:")), resumed
    # the finished trial reported nothing more and was not trained again: its agent is the one it saved
    assert seen["reports_after"] == seen["reports_before"]
    models = tmp_path / "models" / "ppo" / "paper-disturbed"
    for seed in (0, 1):
        agent = load_agent(models / f"seed{seed}")  # two loadable agents
        assert agent.metadata["seed"] == seed and agent.metadata["timesteps"] == 512
        assert agent.metadata["sweep"]["budget"] == {"ppo": {"trials": 2, "agent_steps": 1024}}
    finished = seen["finished_metadata"]
    installed = json.loads((models / f"seed{finished['seed']}" / "metadata.json").read_text())
    assert installed == finished
    summary = json.loads((tmp_path / "models" / "sweeps" / "resume.json").read_text())
    assert [t["status"] for t in summary["trials"]] == ["done", "done"]
    assert summary["budget"] == {"ppo": {"trials": 2, "agent_steps": 1024}}


@needs_namespace
@pytest.mark.slow(sample=True)
def test_a_search_trial_whose_worker_is_killed_is_retried_from_its_checkpoint(tmp_path):
    seen = in_namespace("kill-worker", tmp_path)
    assert seen["code"] == 0, seen["log"]
    summary = json.loads((tmp_path / "models" / "sweeps" / "kill.json").read_text())
    assert summary["kind"] == "search" and len(summary["trials"]) == 2
    assert summary["budget"] == {"ppo": {"trials": 2, "agent_steps": 2 * 4096}}
    assert summary["best"]["objective"] == min(t["objective"] for t in summary["trials"])
    by_trial = {Path(t["path"]).name: t for t in summary["trials"]}
    killed = by_trial[seen["killed_trial"]]
    assert killed["status"] == "done"
    assert seen["killed_after_timesteps"] <= killed["resumed_from_timesteps"] < 4096
    other = next(t for name, t in by_trial.items() if name != seen["killed_trial"])
    assert other["resumed_from_timesteps"] == 0
    samples = []
    for trial in summary["trials"]:
        agent = load_agent(Path(trial["model"]))
        sweep = agent.metadata["sweep"]
        assert agent.metadata["timesteps"] == 4096 and sweep["kind"] == "search"
        assert set(sweep["overrides"]) >= {"learning_rate", "gamma", "clip_range", "n_epochs", "n_steps"}
        assert agent.metadata["hyperparameters"]["learning_rate"] == sweep["overrides"]["learning_rate"]
        samples.append(sweep["overrides"]["learning_rate"])
    assert samples[0] != samples[1]  # two draws of the sampler


def test_the_sweep_projection_schedules_the_committed_trials(capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_sweep", ROOT / "benchmarks" / "bench_sweep.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.makespan([5, 4, 3, 3, 3], 2) == 10  # longest first: 5+3 | 4+3+3
    assert bench.makespan([5, 4, 3, 3, 3], 8) == 5
    result = bench.main(["--no-measure"])
    costs, walls = result["costs"], result["walls"]
    assert set(costs) >= {"ppo-tracking-64envs", "sac-tracking-estimate-5ms", "td3-tracking"} and all(
        c > 0 for c in costs.values()
    )
    trials = [c + bench.LAST_MEASURED["trial_overhead_s"] for c in costs.values()]
    assert walls[1] > walls[8] > walls[64] >= max(trials)  # never below the longest trial
    assert walls[1] >= 10 * 6 * sum(trials) / 2  # 10 seeds x 6 scenarios on 2 cores
    assert "| 64 | 128 |" in capsys.readouterr().out
