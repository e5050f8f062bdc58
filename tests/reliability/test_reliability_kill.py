"""SIGKILL the evaluation CLI (a subprocess) at every step of its commit, and at random instants of its
run, and check that the result set is entirely old or entirely new, that after recovery (what the next
run does first) it still is, that nothing outside the result directory changed, and that no staging is left.

The subprocess runs ``cli.main(...)`` with the commit's file operations counted (writes,
fsyncs, renames, the exchange, unlinks, removals made by :mod:`sarf_gym.evaluation.transaction`); it
kills itself just before or just after operation K. The old set is ``pd`` without figures, the new one
``computed-torque`` and ``smc-sat`` with figures, so that a mix of the two is visible in every file.

The CI sample kills at a few points; ``--slow=all`` at every point, before and after, and at 8 random
instants.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sarf_gym.evaluation import transaction

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
OLD = ["--agents", "pd", "--scenarios", "paper-nominal", "--starts", "reference", "--no-figures"]
NEW = ["--agents", "computed-torque", "smc-sat", "--scenarios", "paper-nominal", "--starts", "reference"]
NEW_FILES = {
    "metrics.csv",
    "summary.md",
    "README.md",
    "figures/summary_reference.png",
    "figures/compare_paper-nominal_reference_error.png",
    "figures/compare_paper-nominal_reference_torque.png",
}
COUNTS = {"kills": 0}
PROJECT_README = "# project\n\nprose that no run rewrites\n"

DRIVER = r"""
import os, shutil, signal, sys, json
from pathlib import Path
import sarf_gym.evaluation.transaction as tx
from sarf_gym.evaluation import cli

at, when = int(os.environ["KILL_AT"]), os.environ["KILL_WHEN"]
count = [0]

def counted(name, fn, only_from_transaction):
    def wrapper(*args, **kwargs):
        if only_from_transaction and sys._getframe(1).f_globals.get("__name__") != tx.__name__:
            return fn(*args, **kwargs)
        count[0] += 1
        if count[0] == at and when == "before":
            os.kill(os.getpid(), signal.SIGKILL)
        result = fn(*args, **kwargs)
        if count[0] == at and when == "after":
            os.kill(os.getpid(), signal.SIGKILL)
        return result
    return wrapper

for name in ("_write", "_fsync", "exchange"):
    setattr(tx, name, counted(name, getattr(tx, name), False))
for module, name in ((os, "rename"), (os, "replace"), (shutil, "rmtree")):
    setattr(module, name, counted(name, getattr(module, name), True))
Path.unlink = counted("unlink", Path.unlink, True)
root = Path(sys.argv[1])
code = cli.main(sys.argv[2:], root=root)
print(json.dumps({"operations": count[0]}))
sys.exit(code)
"""


def run(root: Path, argv, kill_at=0, when="before", timeout=300):
    env = {**os.environ, "KILL_AT": str(kill_at), "KILL_WHEN": when}
    return subprocess.run(
        [sys.executable, "-c", DRIVER, str(root), *argv, "--out", str(root / "results")],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def state(root: Path) -> dict:
    out = root / "results"
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def which_set(root: Path, old: dict) -> str:
    """ "old" (byte for byte) or "new" (every file from the new run), else fails naming the mix."""
    files = state(root)
    if files == old:
        return "old"
    assert set(files) == NEW_FILES, f"neither the old nor the new file set: {sorted(files)}"
    with open(root / "results" / "metrics.csv") as f:
        assert {r["agent"] for r in csv.DictReader(f)} == {"computed-torque", "smc-sat"}
    summary = files["summary.md"].decode()
    assert "| computed-torque |" in summary and "| pd |" not in summary
    assert files["README.md"] == old["README.md"]  # the hand-written file of the result directory stays
    return "new"


def check_after_recovery(root: Path, old: dict) -> str:
    """Old or new right after the kill; after recovery still old or new (a journaled commit rolls forward
    from old to new, never back); the project's README beside it is never touched."""
    before = which_set(root, old)
    transaction.recover(root / "results")  # what the next run does first
    kind = which_set(root, old)
    assert (before, kind) in (("old", "old"), ("old", "new"), ("new", "new"))
    assert (root / "README.md").read_text() == PROJECT_README  # a run writes its result directory only
    assert sorted(p.name for p in root.iterdir()) == ["README.md", "results"], sorted(p.name for p in root.iterdir())
    COUNTS["kills"] += 1
    return kind


@pytest.fixture(scope="module")
def old_state(tmp_path_factory):
    """A directory with a project README and the old result set."""
    root = tmp_path_factory.mktemp("old")
    (root / "README.md").write_text(PROJECT_README)
    (root / "results").mkdir()
    (root / "results" / "README.md").write_text("What each file is (hand-written).\n")
    result = run(root, OLD)
    assert result.returncode == 0, result.stderr
    return root


@pytest.fixture(scope="module")
def operations(old_state, tmp_path_factory):
    root = tmp_path_factory.mktemp("count")
    shutil.copytree(old_state, root, dirs_exist_ok=True)
    result = run(root, NEW)
    assert result.returncode == 0, result.stderr
    assert which_set(root, state(old_state)) == "new"
    return json.loads(result.stdout.strip().splitlines()[-1])["operations"]


def kill_at(old_state, tmp_path, k: int, when: str) -> str:
    root = tmp_path / f"{when}{k}"
    shutil.copytree(old_state, root)
    result = run(root, NEW, kill_at=k, when=when)
    assert result.returncode == -signal.SIGKILL, (k, when, result.returncode, result.stderr[-2000:])
    return check_after_recovery(root, state(old_state))


@pytest.mark.slow(sample=True)
def test_kills_at_sample_points_of_the_commit(old_state, operations, tmp_path):
    kinds = [
        kill_at(old_state, tmp_path, k, when)
        for k, when in ((1, "before"), (operations // 2, "after"), (operations - 3, "before"), (operations, "before"))
    ]
    assert kinds[0] == "old" and kinds[-1] == "new"


@pytest.mark.slow
def test_kills_at_every_point_of_the_commit(old_state, operations, tmp_path):
    kinds = {(k, when): kill_at(old_state, tmp_path, k, when) for k in range(1, operations + 1) for when in ("before", "after")}
    # after recovery: old until the journal is written, new from it on (one switch)
    order = [kinds[(k, when)] for k in range(1, operations + 1) for when in ("before", "after")]
    assert order[0] == "old" and order[-1] == "new" and order == sorted(order, key=["old", "new"].index)
    print(f"\nkill points: {len(kinds)}, old {order.count('old')}, new {order.count('new')}")


@pytest.mark.slow
def test_kills_at_random_instants_of_the_run(old_state, tmp_path):
    rng = np.random.default_rng(0)
    shutil.copytree(old_state, tmp_path / "timing")
    started = time.perf_counter()
    assert run(tmp_path / "timing", NEW).returncode == 0
    duration = time.perf_counter() - started
    for i, delay in enumerate(rng.uniform(0.2, duration, 8)):
        root = tmp_path / f"t{i}"
        shutil.copytree(old_state, root)
        process = subprocess.Popen(
            [sys.executable, "-c", DRIVER, str(root), *NEW, "--out", str(root / "results")],
            env={**os.environ, "KILL_AT": "0", "KILL_WHEN": "before"},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(delay)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=60)
        check_after_recovery(root, state(old_state))


def test_count_of_kills():
    print(f"\nkills survived so far in this session: {COUNTS['kills']}")
