"""Corrupt checkpoints: truncations and damage of the real saved agents in ``agents/models/`` (PPO, SAC,
TD3 and the residual PPO) are each refused by ``SB3Agent.load`` with a ValueError naming the file; none
loads, none fails with another exception. Each file of the safe format is cut twice over: with the manifest
as saved (its sha256 refuses the cut) and with the manifest rewritten to match the cut (as a forger would:
the file's own parser must refuse it: JSON, or safetensors' header and sizes).

SB3's own zips (read only with ``trust_pickle``, from the git history the committed agents were converted
from) are stored uncompressed and ``policy.pth`` is itself a zip, so a truncated ``model.zip`` often still
opens as a zip (the inner archive's directory is found): the members and their CRCs are what tell.

The CI sample cuts each file at a few dozen offsets; ``--slow=all`` cuts every weights file at 400 offsets and
every JSON file at every 3rd byte.
"""

from __future__ import annotations

import shutil
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401

pytest.importorskip("stable_baselines3")

from sarf_gym.rl.agent_files import MANIFEST, METADATA, NORMALIZER, POLICY, WEIGHTS, rehash  # noqa: E402
from sarf_gym.rl.sb3_agent import SB3Agent  # noqa: E402

MODELS = Path(__file__).resolve().parents[2] / "agents" / "models"
AGENTS = {
    # the small-batch label of each algorithm (ppo's and sac's retired to agents/retired/)
    label.removesuffix("-tracking"): next(MODELS.parent.glob(f"*/{label}/randomised/seed0"))
    for label in ("ppo-tracking", "sac-tracking", "td3-tracking")
}
AGENTS["ppo-residual-smc-sat"] = MODELS.parent / "retired" / "ppo-residual-smc-sat" / "randomised" / "seed0"
COUNTS = {"truncations refused": 0}


@pytest.fixture(scope="module")
def env():
    return gym.make("ScaraRRP-v0")


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    print(f"\ncorrupt checkpoints: {COUNTS}")


def offsets(size: int, count: int, members=()) -> list[int]:
    """``count`` cuts spread over the file, plus each member's header and data boundaries (and +-1)."""
    cuts = set(np.linspace(0, size - 1, count).astype(int).tolist()) | {size - 1, size - 22}
    for info in members:
        for edge in (info.header_offset, info.header_offset + 30 + len(info.filename) + info.file_size):
            cuts |= {edge - 1, edge, edge + 1}
    return sorted(c for c in cuts if 0 <= c < size)


def refuses(env, path: Path, name: str, **kwargs) -> None:
    with pytest.raises(ValueError) as info:
        SB3Agent.load(path, env=env, **kwargs)
    assert str(path / name) in str(info.value), info.value
    COUNTS["truncations refused"] += 1


def truncations(env, tmp_path, label: str, name: str, count: int, every_byte: bool = False) -> None:
    """Cuts of the safe file ``name``, the manifest as saved and rewritten to match (the manifest's own cuts
    need no rewriting)."""
    src = AGENTS[label]
    path = tmp_path / label / name  # one copy per damaged file
    shutil.copytree(src, path)
    data = (src / name).read_bytes()
    for cut in range(0, len(data), 3) if every_byte else offsets(len(data), count):
        if data[:cut].rstrip() == data.rstrip():
            continue  # only the final newline cut: the same JSON
        (path / name).write_bytes(data[:cut])
        refuses(env, path, name)
        if name != MANIFEST:
            rehash(path, [name])
            refuses(env, path, name)
            shutil.copy(src / MANIFEST, path / MANIFEST)
    (path / name).write_bytes(data)
    assert SB3Agent.load(path, env=env).name == AGENTS[label].parts[-3]  # the intact copy loads


@pytest.mark.slow(sample=True)
@pytest.mark.parametrize("label", list(AGENTS))
def test_truncated_models_are_refused_sample(env, tmp_path, label):
    truncations(env, tmp_path, label, WEIGHTS, 24)
    for name in (NORMALIZER, POLICY, METADATA, MANIFEST):
        truncations(env, tmp_path, label, name, 12)


@pytest.mark.slow
@pytest.mark.parametrize("label", list(AGENTS))
def test_truncated_models_are_refused_everywhere(env, tmp_path, label):
    truncations(env, tmp_path, label, WEIGHTS, 400)
    for name in (NORMALIZER, POLICY, METADATA, MANIFEST):
        truncations(env, tmp_path, label, name, 0, every_byte=True)


def pickled_truncations(env, path: Path, name: str, count: int, label: str) -> None:
    data = (path / name).read_bytes()
    members = zipfile.ZipFile(path / name).infolist() if name.endswith(".zip") else ()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r".*\(trust_pickle=True\)", UserWarning)
        for cut in offsets(len(data), count, members):
            (path / name).write_bytes(data[:cut])
            refuses(env, path, name, trust_pickle=True)
        (path / name).write_bytes(data)
        assert SB3Agent.load(path, env=env, trust_pickle=True).name == label  # the intact copy loads


@pytest.mark.slow(sample=True)
@pytest.mark.parametrize("label", ["ppo", "sac"])
def test_truncated_sb3_files_are_refused_with_trust_pickle(env, label, pickled_agent):
    path = pickled_agent(AGENTS[label])
    pickled_truncations(env, path, "model.zip", 24, AGENTS[label].parts[-3])
    pickled_truncations(env, path, "vecnormalize.pkl", 12, AGENTS[label].parts[-3])


@pytest.mark.slow(sample=True)
def test_a_damaged_byte_inside_a_member_fails_its_crc(env, pickled_agent):
    path = pickled_agent(AGENTS["ppo"])
    data = bytearray((path / "model.zip").read_bytes())
    info = zipfile.ZipFile(path / "model.zip").getinfo("policy.pth")
    data[info.header_offset + 30 + len(info.filename) + info.file_size // 2] ^= 0xFF
    (path / "model.zip").write_bytes(bytes(data))
    with pytest.warns(UserWarning, match="trust_pickle=True"):
        with pytest.raises(ValueError, match="member 'policy.pth' fails its CRC check"):
            SB3Agent.load(path, env=env, trust_pickle=True)


@pytest.mark.slow(sample=True)
def test_a_zip_without_sb3s_members_is_refused(env, pickled_agent):
    path = pickled_agent(AGENTS["ppo"])
    with zipfile.ZipFile(path / "model.zip", "w") as archive:
        archive.writestr("other.txt", "hello")
    with pytest.warns(UserWarning, match="trust_pickle=True"):
        with pytest.raises(ValueError, match=r"lacks \['data', 'policy.pth'\]"):
            SB3Agent.load(path, env=env, trust_pickle=True)
    with zipfile.ZipFile(path / "model.zip", "w"):
        pass  # an empty zip
    with pytest.warns(UserWarning, match="trust_pickle=True"):
        with pytest.raises(ValueError, match="lacks"):
            SB3Agent.load(path, env=env, trust_pickle=True)
