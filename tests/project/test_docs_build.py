"""The documentation site builds with warnings as errors (the command of docs/conf.py and the README)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.integration
def test_the_docs_build_with_warnings_as_errors(tmp_path):
    for module in ("sphinx", "myst_parser", "furo"):
        pytest.importorskip(module, reason=f"{module} is not installed: pip install -c constraints.txt -e '.[docs]'")
    # SARF_DOCS_SKIP_API passes through: a checkout without the documented modules leaves the API pages out
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-b",
            "html",
            "-q",
            "-d",
            str(tmp_path / "doctrees"),
            str(ROOT / "docs"),
            str(tmp_path / "html"),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, (done.stdout + done.stderr)[-5000:]
    for page in ("index", "environment", "scenarios", "results", "rl", "changelog"):
        assert (tmp_path / "html" / f"{page}.html").is_file(), page
    environment = (tmp_path / "html" / "environment.html").read_text()
    assert "Observation Space" in environment and "observe_velocity_change" in environment  # generated from the code
