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
    parser.addoption("--tier", choices=("unit", "integration", "all"), default="unit",
                     help="which tier runs: unit (the default), integration, or all (the README's test command)")
    parser.addoption("--slow", choices=("none", "sample", "all"), default="sample",
                     help="which @pytest.mark.slow tests run: none, the CI sample (default), or all")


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
