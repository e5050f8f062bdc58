"""The README's commands are the ones CI runs."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def readme_commands() -> dict[str, str]:
    rows = re.findall(r"^\| (run the [^|]+?) \| `([^`]+)` \|$", (ROOT / "README.md").read_text(), re.M)
    return dict(rows)


def test_readme_has_the_two_commands():
    commands = readme_commands()
    assert set(commands) == {"run the main job", "run the tests"}
    for command in commands.values():
        assert "-c constraints.txt" in command  # torch pinned on the install path


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert readme_commands()["run the tests"] in ci


def test_constraints_pin_the_cpu_torch():
    assert "torch==2.13.0" in (ROOT / "constraints.txt").read_text().split()
