"""The docs' tuning-budget table: each algorithm's agent steps, summed from the files that record them."""

import json
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
sarf_docs = pytest.importorskip("sarf_docs", reason="the docs extension needs sphinx: pip install -e '.[docs]'")


@pytest.mark.parametrize(
    "header, runs",
    [
        ("# Seed 0. sarf-train --algo ppo ...", 1),
        ("# Seeds 0 (and 3). sarf-train ...", 2),
        ("# Seeds 0 (to 4; --timesteps 2000000 for ...", 5),
        ("# log_std_init -3.5.", 1),
    ],
)
def test_a_probe_yaml_counts_the_runs_its_header_names(header, runs):
    assert sarf_docs._probe_runs(header) == runs


def test_the_table_sums_searches_probes_and_labels_per_algorithm():
    rows = {line.split(" | ")[0].strip("| "): line for line in sarf_docs.tuning_budget([]).splitlines()[2:]}
    assert set(rows) == {"PPO", "RecurrentPPO", "SAC", "TD3"}
    sac_probes = [p for p in (ROOT / "experiments").glob("**/sac-*.yml")]
    steps = sum(yaml.safe_load(p.read_text())["ScaraRRP-v0"]["n_timesteps"] for p in sac_probes)
    assert f"{len(sac_probes)} configs" in rows["SAC"] and sarf_docs._agent_steps(steps) in rows["SAC"]
    search = json.loads((ROOT / "agents" / "models" / "sweeps" / "tracking-td3.json").read_text())["budget"]["td3"]
    assert f"{search['trials']} trials, {sarf_docs._agent_steps(search['agent_steps'])}" in rows["TD3"]
