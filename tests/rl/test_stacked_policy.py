"""The stacked forward of several trained policies: every row the bits of its own policy's decision alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sarf_gym.evaluation.benchmark import Episode, build_agent
from sarf_gym.evaluation.rollout import make_eval_env
from sarf_gym.rl.sb3_agent import deterministic_action
from sarf_gym.rl.stacked_policy import StackedPolicies

MODELS = Path(__file__).resolve().parents[2] / "agents" / "models"
RETIRED = MODELS.parent / "retired"  # ppo-tracking and sac-tracking, retired from the tables
#: One label per algorithm and per architecture: PPO [64, 64] tanh, SAC [64, 64] relu + tanh, TD3 [256, 256].
LABELS = ("ppo-tracking", "sac-tracking", "td3-tracking")


def _policies(label: str) -> list:
    policies = []
    root = MODELS if (MODELS / label).is_dir() else RETIRED
    for path in sorted((root / label).glob("*/seed*"))[:3]:
        env = make_eval_env("paper-nominal")
        agent, _ = build_agent(Episode(label, str(path), "paper-nominal", "rest", 0), env)
        agent.reset(0)
        policies.append(agent._policy)
    return policies


def _inputs(policy, rows: int, seed: int) -> np.ndarray:
    """Normalised-looking policy inputs: entries from 1e-5 to 10 in size, of both signs, some at the clip."""
    rng = np.random.default_rng(seed)
    size = policy.observation_space.shape[0]
    x = rng.standard_normal((rows, size)) * 10.0 ** rng.uniform(-5, 1, (rows, size))
    return np.clip(x, -10.0, 10.0).astype(np.float32)


@pytest.mark.parametrize("label", LABELS)
@pytest.mark.parametrize("rows", [1, 2, 7, 40])
def test_every_row_gets_its_own_policys_bits(label, rows):
    policies = _policies(label)
    owner = np.arange(rows) % len(policies)
    x = _inputs(policies[0], rows, rows)
    stacked = StackedPolicies([policies[p] for p in owner])
    together = stacked(x)
    alone = np.stack([deterministic_action(policies[p], x[i]) for i, p in enumerate(owner)])
    assert together.dtype == alone.dtype == np.float32
    assert np.array_equal(together, alone)


def test_the_same_input_through_different_policies_gives_each_its_own_action():
    policies = _policies("ppo-tracking")
    x = np.repeat(_inputs(policies[0], 1, 0), len(policies), axis=0)
    actions = StackedPolicies(policies)(x)
    assert all(np.array_equal(actions[i], deterministic_action(p, x[i])) for i, p in enumerate(policies))
    assert len({a.tobytes() for a in actions}) == len(policies)


def test_policies_of_another_architecture_or_a_wrong_batch_are_refused():
    ppo, td3 = _policies("ppo-tracking")[0], _policies("td3-tracking")[0]
    with pytest.raises(ValueError, match="policy 1 has layers"):
        StackedPolicies([ppo, td3])
    with pytest.raises(ValueError, match="not a plain MLP"):
        StackedPolicies([ppo, None])
    with pytest.raises(ValueError, match=r"shape \(2, n\)"):
        StackedPolicies([ppo, ppo])(np.zeros((3, ppo.observation_space.shape[0]), dtype=np.float32))
