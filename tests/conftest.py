"""Slow tests: ``@pytest.mark.slow`` ones are skipped by default, except those marked
``@pytest.mark.slow(sample=True)``, which form the bounded sample that ``pytest -q`` (and so CI) runs.
``pytest --slow=all`` runs every slow test, ``--slow=none`` none."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_pytest_tmp(tmp_path_factory):
    """SB3 makes a log directory at every ``learn`` (``$SB3_LOGDIR``, else a new ``/tmp/SB3-<date-time>``):
    the tests' go under pytest's own temporary directory, which it cleans, not into /tmp."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))
        yield


def pytest_configure(config):
    # the integration tier's marker, until pyproject.toml registers it (then this adds nothing)
    if not any(line.split(":", 1)[0].split("(", 1)[0].strip() == "integration" for line in config.getini("markers")):
        config.addinivalue_line("markers", "integration: builds or runs the whole of something (the docs, ...)")


def pytest_addoption(parser):
    parser.addoption("--slow", choices=("none", "sample", "all"), default="sample",
                     help="which @pytest.mark.slow tests run: none, the CI sample (default), or all")


def pytest_collection_modifyitems(config, items):
    mode = config.getoption("--slow")
    for item in items:
        marker = item.get_closest_marker("slow")
        if marker is None or mode == "all" or (mode == "sample" and marker.kwargs.get("sample", False)):
            continue
        item.add_marker(pytest.mark.skip(reason=f"slow test: run with --slow=all (mode is {mode})"))
