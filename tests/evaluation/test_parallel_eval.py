"""The benchmark on worker processes (``--workers N``): the same output files as a serial run but for the
timing metric, the driver's registry in the workers, errors, and the per-process cache of trained agents."""

import csv
import io
from pathlib import Path

import pytest

from sarf_gym import agents
from sarf_gym.evaluation import cli, make_eval_env
from sarf_gym.evaluation.benchmark import Episode, build_agent, episodes, kept_episodes, run_episode, run_episodes, serial_runner
from sarf_gym.reporting.report import HEADLINE

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "agents" / "models"
TIMING = "compute_time_per_step_us"


def without_timing_rows(text: str) -> str:
    rows = list(csv.reader(io.StringIO(text)))
    return "\n".join(",".join(r) for r in rows if r[5] != TIMING)


def without_timing_column(text: str) -> str:
    column = 1 + [key for key, _, _ in HEADLINE].index(TIMING)
    out = []
    for line in text.splitlines():
        if line.startswith("|"):
            cells = line.split("|")
            del cells[column + 1]  # cells[0] is the empty string before the first bar
            line = "|".join(cells)
        out.append(line)
    return "\n".join(out)


def untimed(rows):
    return [row for row in rows if row[5] != TIMING]


def files_of(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


@pytest.mark.slow(sample=True)
def test_workers_write_the_same_files_as_a_serial_run_but_for_the_timing_metric(tmp_path):
    argv = [
        "--agents",
        "rbf-fuzzy-vsc",
        "pd",
        "ppo-tracking-64envs",
        "--scenarios",
        "paper-disturbed",
        "noisy",
        "--seeds",
        "0",
        "1",
        "--starts",
        "reference",
        "--models",
        str(MODELS),
    ]
    assert cli.main([*argv, "--workers", "1", "--out", str(tmp_path / "serial")], root=ROOT) == 0
    assert cli.main([*argv, "--workers", "2", "--out", str(tmp_path / "parallel")], root=ROOT) == 0
    serial, parallel = files_of(tmp_path / "serial"), files_of(tmp_path / "parallel")
    assert set(serial) == set(parallel)
    assert {"metrics.csv", "summary.md", "table2.md"} <= set(serial) and sum(k.endswith(".png") for k in serial) >= 10

    for name in serial:
        a, b = serial[name], parallel[name]
        if name.endswith(".md"):  # the provenance line names the command as given
            command = f" --workers 2 --out {tmp_path / 'parallel'}`".encode()
            assert command in b
            b = b.replace(command, f" --workers 1 --out {tmp_path / 'serial'}`".encode())
        if name == "metrics.csv":
            assert without_timing_rows(a.decode()) == without_timing_rows(b.decode())
            timings = [r for r in csv.DictReader(io.StringIO(b.decode())) if r["metric"] == TIMING]
            assert timings and all(float(r["value"]) > 0 for r in timings)
        elif name == "summary.md":
            assert without_timing_column(a.decode()) == without_timing_column(b.decode())
        else:
            assert a == b, name  # table2.md and every figure, byte for byte


def test_an_agent_registered_in_the_driver_runs_in_the_workers(tmp_path, monkeypatch):
    from sarf_gym.agents.classical import PDAgent

    monkeypatch.setattr(agents, "_REGISTRY", dict(agents._REGISTRY))
    agents.register("stiff-pd", lambda env, **kw: PDAgent(env, k_p=900.0, **kw))  # a closure: pickled by value
    out = tmp_path / "res"
    argv = [
        "--agents",
        "stiff-pd",
        "pd",
        "--scenarios",
        "paper-nominal",
        "--starts",
        "reference",
        "rest",
        "--no-figures",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    assert cli.main(argv, root=tmp_path) == 0
    with open(out / "metrics.csv") as f:
        rms = {
            (r["agent"], r["start"]): r["value"]
            for r in csv.DictReader(f)
            if r["metric"] == "rms_error_after_1s" and r["joint"] == "1"
        }
    assert len(rms) == 4 and rms[("stiff-pd", "rest")] != rms[("pd", "rest")]


def test_an_episode_that_fails_in_a_worker_fails_the_run_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(agents, "_REGISTRY", dict(agents._REGISTRY))

    def broken(env, **kwargs):
        raise RuntimeError("broken agent factory")

    agents.register("broken", broken)
    out = tmp_path / "res"
    with pytest.raises(RuntimeError, match="broken agent factory"):
        cli.main(
            [
                "--agents",
                "pd",
                "broken",
                "--scenarios",
                "paper-nominal",
                "--starts",
                "reference",
                "rest",
                "--no-figures",
                "--workers",
                "2",
                "--out",
                str(out),
            ],
            root=tmp_path,
        )
    assert not out.exists()


def test_results_come_back_in_episode_order_whatever_order_they_finish_in():
    jobs = episodes(["pd", "smc-sat"], ["paper-nominal"], ["reference"], [0], {})

    def reversed_runner(tasks):
        yield from reversed(list(serial_runner(tasks)))

    forward = run_episodes(jobs, 0, progress=False)
    backward = run_episodes(jobs, 0, progress=False, runner=reversed_runner)
    assert untimed(forward[0]) == untimed(backward[0]) and len(forward[0]) == len(backward[0])
    groups = [("pd", "paper-nominal", "reference"), ("smc-sat", "paper-nominal", "reference")]
    assert list(forward[1]) == list(backward[1]) == groups


def test_kept_episodes_are_the_first_seed_and_first_trained_seed_of_each_group():
    rl = {"ppo": ["m0", "m1"]}
    jobs = episodes(["pd", "ppo"], ["paper-nominal", "noisy"], ["reference"], [3, 4], rl)
    keep = kept_episodes(jobs, 3)
    kept = [(jobs[i].agent, jobs[i].model, jobs[i].scenario, jobs[i].seed) for i in sorted(keep)]
    assert kept == [
        ("pd", None, "paper-nominal", 3),
        ("ppo", "m0", "paper-nominal", 3),
        ("pd", None, "noisy", 3),
        ("ppo", "m0", "noisy", 3),
    ]


def test_a_trained_agent_loaded_once_per_process_acts_as_a_freshly_loaded_one():
    from sarf_gym.evaluation import make_eval_env, rollout
    from sarf_gym.rl.sb3_agent import SB3Agent

    path = MODELS.parent / "retired" / "ppo-residual-smc-sat" / "randomised" / "seed0"
    episode = Episode("ppo-residual-smc-sat", str(path), "noisy", "reference", 1)
    first, _ = run_episode(episode, keep_trajectory=False)
    env = make_eval_env("noisy", 1, "reference")
    cached, _ = build_agent(episode, env)
    assert cached.model is build_agent(episode, make_eval_env("noisy", 1))[0].model  # one load per process
    again = rollout(env, cached, 1)
    env = make_eval_env("noisy", 1, "reference")
    fresh = rollout(env, SB3Agent.load(path, env=env), 1)
    assert (again.torque == fresh.torque).all() and (again.q == fresh.q).all()
    assert untimed(run_episode(episode, keep_trajectory=False)[0]) == untimed(first)


def test_a_trained_agent_is_evaluated_with_torch_on_one_thread():
    """As in training; with more, workers that share cores wait on torch's threads (450 us a step for TD3)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        model = sorted((MODELS / "td3-tracking").glob("*/seed0"))[0]
        build_agent(Episode("td3-tracking", str(model), "paper-nominal", "reference", 0), make_eval_env("paper-nominal"))
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
