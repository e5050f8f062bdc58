"""Slow tests: ``@pytest.mark.slow`` ones are skipped by default, except those marked
``@pytest.mark.slow(sample=True)``, which form the bounded sample that ``pytest -q`` (and so CI) runs.
``pytest --slow=all`` runs every slow test, ``--slow=none`` none."""

import pytest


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
