"""What tests/rl/test_cluster.py runs inside a network namespace that has only ``lo`` (``unshare -n``): each
scenario starts a local Ray (127.0.0.1, 2 CPUs, no dashboard), drives it, and prints one JSON line with
what it saw. The test makes the assertions.

    python tests/rl/ray_scenarios.py evaluate OUT_DIR
    python tests/rl/ray_scenarios.py resume WORK_DIR        # a 2-trial grid; the driver is killed, then rerun
    python tests/rl/ray_scenarios.py kill-worker WORK_DIR   # a 2-trial search; a trial's worker is killed
    python tests/rl/ray_scenarios.py evaluate-yaml WORK_DIR # a 2-trial search of ppo-tracking, its YAML first
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# tiny trainings: a rollout of 4 envs x 64 steps, one epoch; no evaluation callback
TINY = ["--hyperparams", "n_steps:64", "batch_size:64", "n_epochs:1", "--eval-freq", "1000000000", "--cpus", "2"]
DEADLINE_S = 240


def results(storage: Path, name: str) -> dict[str, list[dict]]:
    """Every trial's reported results so far (Tune's result.json in each trial directory)."""
    out = {}
    for path in sorted((storage / name).glob("*/result.json")):
        lines = []
        for line in path.read_text().splitlines():
            try:
                lines.append(json.loads(line))
            except json.JSONDecodeError:  # a line being written
                break
        out[path.parent.name] = lines
    return out


def statuses(storage: Path, name: str) -> dict[str, str]:
    """Trial id -> status in the newest experiment state Tune saved ({} while there is none, or it is being written)."""
    states = sorted((storage / name).glob("experiment_state-*.json"))
    try:
        data = json.loads(states[-1].read_text())
        return {t["trial_id"]: t["status"] for t in (json.loads(entry[0]) for entry in data["trial_data"])}
    except (IndexError, json.JSONDecodeError, KeyError, OSError):
        return {}


def wait_for(predicate, proc, what: str):
    deadline = time.monotonic() + DEADLINE_S
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        if proc.poll() is not None:
            raise RuntimeError(f"the sweep ended (code {proc.returncode}) before {what}")
        time.sleep(0.05)
    raise TimeoutError(f"no {what} within {DEADLINE_S} s")


def tear_tune_state(experiment: Path) -> list[str]:
    """Cut Tune's newest experiment state and the searcher state saved with it to half their bytes: what a
    driver killed while Tune uploads them leaves (it writes them in place, from a background thread, just
    after the state the test waits for appears). The kill lands there only now and then; the torn files, always."""
    states = sorted(experiment.glob("experiment_state-*.json"))
    session = states[-1].name[len("experiment_state-") : -len(".json")]
    torn = sorted(p for p in experiment.iterdir() if p.name.endswith((f"-{session}.json", f"-{session}.pkl")))
    for path in torn:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    return [p.name for p in torn]


def end_session(proc) -> None:
    """Wait for the driver's process group (Ray's processes share the driver's fate) to be gone; end what is left."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)


def sweep(args, log: Path):
    """``sarf-sweep ARGS`` in its own process group, with the log's directory as its root (TensorBoard logs)."""
    return subprocess.Popen(
        [sys.executable, "-m", "sarf_gym.rl.sweep", *args],
        start_new_session=True,
        cwd=log.parent,
        stdout=log.open("ab"),
        stderr=subprocess.STDOUT,
    )


def evaluate(out: Path) -> dict:
    from sarf_gym.evaluation import cli

    argv = [
        "--agents",
        "pd",
        "smc-sat",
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
        str(ROOT / "agents" / "models"),
        "--no-figures",
    ]
    cli.main([*argv, "--workers", "2", "--ray", "--out", str(out / "ray")], root=ROOT)
    cli.main([*argv, "--workers", "1", "--out", str(out / "local")], root=ROOT)
    return {"ray_modules_in_driver": "ray" in sys.modules}


def resume(work: Path) -> dict:
    storage, models, log = work / "storage", work / "models", work / "sweep.log"
    args = [
        "grid",
        "--algos",
        "ppo",
        "--seeds",
        "0",
        "1",
        "--timesteps",
        "512",
        "--checkpoint-freq",
        "128",
        "--max-concurrent",
        "1",
        "--name",
        "resume",
        "--storage",
        str(storage),
        "--out",
        str(models),
        *TINY,
    ]
    first = sweep(args, log)

    def a_finished_trial():  # finished as Tune's saved experiment state says: what a restore reads
        done = [trial for trial, status in statuses(storage, "resume").items() if status == "TERMINATED"]
        return done[0] if done else None

    finished = wait_for(a_finished_trial, first, "a finished trial")
    os.kill(first.pid, signal.SIGKILL)  # the driver only: Ray's processes share its fate
    first.wait()
    end_session(first)
    torn = tear_tune_state(storage / "resume")
    before = results(storage, "resume")
    final = sorted((storage / "resume" / finished).glob("checkpoint_*/agent/metadata.json"))[-1]
    snapshot = json.loads(final.read_text())
    second = sweep(args, log)
    code = second.wait(timeout=DEADLINE_S)
    end_session(second)
    return {
        "finished_trial": finished,
        "torn": torn,
        "reports_before": len(before[finished]),
        "reports_after": len(results(storage, "resume")[finished]),
        "finished_metadata": snapshot,
        "second_code": code,
        "log": log.read_text()[-4000:],
    }


def kill_worker(work: Path) -> dict:
    storage, models, log = work / "storage", work / "models", work / "sweep.log"
    args = [
        "search",
        "--algo",
        "ppo",
        "--trials",
        "2",
        "--timesteps",
        "4096",
        "--checkpoint-freq",
        "256",
        "--name",
        "kill",
        "--storage",
        str(storage),
        "--out",
        str(models),
        "--max-failures",
        "2",
        *TINY,
    ]
    proc = sweep(args, log)

    def a_checkpointed_trial():
        for trial, lines in results(storage, "kill").items():
            if lines and not lines[-1].get("final"):
                return trial, lines[-1]
        return None

    trial, seen = wait_for(a_checkpointed_trial, proc, "a trial checkpoint")
    os.kill(seen["pid"], signal.SIGKILL)  # the Ray worker that runs the trial
    code = proc.wait(timeout=DEADLINE_S)
    end_session(proc)
    return {
        "killed_trial": trial,
        "killed_pid": seen["pid"],
        "killed_after_timesteps": seen["timesteps"],
        "code": code,
        "log": log.read_text()[-4000:],
    }


def evaluate_yaml(work: Path) -> dict:
    storage, models, log = work / "storage", work / "models", work / "sweep.log"
    args = [
        "search",
        "--algo",
        "ppo",
        "--yaml",
        "ppo-tracking",
        "--batched",
        "--evaluate-yaml",
        "--trials",
        "2",
        "--timesteps",
        "1024",
        "--name",
        "yaml",
        "--storage",
        str(storage),
        "--out",
        str(models),
        *TINY,
    ]
    proc = sweep(args, log)
    code = proc.wait(timeout=DEADLINE_S)
    end_session(proc)
    return {"code": code, "log": log.read_text()[-4000:]}


if __name__ == "__main__":
    mode, path = sys.argv[1], Path(sys.argv[2])
    path.mkdir(parents=True, exist_ok=True)
    result = {"evaluate": evaluate, "resume": resume, "kill-worker": kill_worker, "evaluate-yaml": evaluate_yaml}[mode](path)
    print(json.dumps(result))
