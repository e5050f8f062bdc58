"""Test tiers.

- The **unit** tier is what plain ``pytest`` runs: fast tests of one part each (at most 90 s in all on a
  2-core machine), for a contributor's edit-and-check loop.
- The **integration** tier (``@pytest.mark.integration``, or ``pytestmark`` for a whole file) runs whole
  programs: trainings, benchmark runs, worker processes, Ray, the built wheel, the docs build, the full
  matrices of bit-equality checks. ``pytest --tier=all`` runs both tiers; it is the README's test command,
  and CI's.
- ``@pytest.mark.slow`` tests (soak and exhaustive runs) are skipped in both tiers except those marked
  ``@pytest.mark.slow(sample=True)``, the bounded sample that ``--tier=all`` runs; ``--slow=all`` runs every
  slow test, ``--slow=none`` none.
"""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_pytest_tmp(tmp_path_factory):
    """SB3 makes a log directory at every ``learn`` (``$SB3_LOGDIR``, else a new ``/tmp/SB3-<date-time>``):
    the tests' go under pytest's own temporary directory, which it cleans, not into /tmp."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))
        yield


def pytest_addoption(parser):
    parser.addoption(
        "--tier",
        choices=("unit", "integration", "all"),
        default="unit",
        help="which tier runs: unit (the default), integration, or all (the README's test command)",
    )
    parser.addoption(
        "--slow",
        choices=("none", "sample", "all"),
        default="sample",
        help="which @pytest.mark.slow tests run: none, the CI sample (default), or all",
    )


def pytest_collection_modifyitems(config, items):
    tier, slow = config.getoption("--tier"), config.getoption("--slow")
    kept, deselected = [], []
    for item in items:
        # a slow test is an integration test too: the unit tier runs none of them
        integration = item.get_closest_marker("integration") is not None or item.get_closest_marker("slow") is not None
        in_tier = tier == "all" or (tier == "integration") == integration
        (kept if in_tier else deselected).append(item)
        marker = item.get_closest_marker("slow")
        if not in_tier or marker is None or slow == "all" or (slow == "sample" and marker.kwargs.get("sample", False)):
            continue
        item.add_marker(pytest.mark.skip(reason=f"slow test: run with --slow=all (mode is {slow})"))
    if deselected:  # as -m does: counted as deselected, not reported one by one
        config.hook.pytest_deselected(items=deselected)
        items[:] = kept


#: The last commit whose ``agents/models`` held SB3's pickled files (``model.zip``, ``vecnormalize.pkl``), from
#: which the committed agents were converted to the safe format (``python -m sarf_gym.rl.agent_files convert``).
PICKLED_AGENTS_COMMIT = "0bc7a976deec9d276e94d5560a17d4631d96a964"


@pytest.fixture
def pickled_agent(tmp_path):
    """``copy(agent_dir)``: a new directory holding the committed agent's ``metadata.json`` and the SB3 files it
    was converted from, read from git history (:data:`PICKLED_AGENTS_COMMIT`) and checked against the sha256 its
    manifest records of them (``converted_from``). Skips where git or that commit is not at hand (a shallow
    clone)."""
    import hashlib
    import json
    import shutil
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    if shutil.which("git") is None:
        pytest.skip("needs git: the pickled agents are in the history only")
    if (
        subprocess.run(
            ["git", "-C", str(root), "cat-file", "-e", f"{PICKLED_AGENTS_COMMIT}^{{commit}}"], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip(f"needs the commit {PICKLED_AGENTS_COMMIT[:10]} (a full clone): the pickled agents are there")
    count = iter(range(10**6))

    def copy(agent_dir) -> Path:
        agent_dir = Path(agent_dir).resolve()
        # a retired label (agents/retired/) was under agents/models/ at that commit
        relative = agent_dir.relative_to(root).as_posix().replace("agents/retired/", "agents/models/", 1)
        dest = tmp_path / f"pickled-{next(count)}" / agent_dir.name
        dest.mkdir(parents=True)
        shutil.copy(agent_dir / "metadata.json", dest / "metadata.json")
        recorded = json.loads((agent_dir / "manifest.json").read_text())["converted_from"]
        for name, digest in recorded.items():
            data = subprocess.run(
                ["git", "-C", str(root), "show", f"{PICKLED_AGENTS_COMMIT}:{relative}/{name}"], capture_output=True, check=True
            ).stdout
            assert hashlib.sha256(data).hexdigest() == digest, f"{relative}/{name} of {PICKLED_AGENTS_COMMIT[:10]}"
            (dest / name).write_bytes(data)
        return dest

    return copy
