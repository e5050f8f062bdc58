"""sarf_gym._utils.provenance: the commit that outputs are stamped with, and whether the checkout was modified."""

import os
import subprocess

from sarf_gym._utils.provenance import git_commit


def test_commit_and_dirty_flag_of_a_checkout(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo)]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / "f.txt").write_text("a")
    subprocess.run(git + ["add", "f.txt"], check=True)
    subprocess.run(git + ["commit", "-qm", "one"], check=True)
    head = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert len(head) >= 7
    assert git_commit(repo) == (head, False)
    (repo / "new-output.csv").write_text("x")  # untracked: outputs and models do not count
    assert git_commit(repo) == (head, False)
    (repo / "f.txt").write_text("b")
    assert git_commit(repo) == (head, True)
    subprocess.run(git + ["add", "f.txt"], check=True)  # staged counts too
    assert git_commit(repo) == (head, True)


def test_outside_a_checkout_the_commit_is_unknown(tmp_path):
    assert git_commit(tmp_path) == ("unknown", False)


def test_the_machine_names_its_cpu():
    from sarf_gym._utils import provenance

    model = provenance.cpu_model()
    assert model and model in provenance.machine() and f"{os.cpu_count()} CPUs" in provenance.machine()


def test_a_stamp_names_the_cpu_features_the_numbers_were_made_with():
    from sarf_gym._utils.provenance import cpu_features, stamp

    features = cpu_features()
    assert features.startswith("numpy SIMD ") and "OPENBLAS_CORETYPE" in features
    assert stamp("Generated", "cmd", "abc123", False).endswith(f"CPU features: {features}.")
