"""Evaluation: the single env factory and rollout, the metrics, and the paper's Table 2.

from sarf_gym.evaluation import make_eval_env, rollout, episode_metrics
"""

from sarf_gym.evaluation.metrics import METRIC_UNITS, episode_metrics
from sarf_gym.evaluation.rollout import EVAL_SCENARIOS, RANDOM_SCENARIOS, STARTS, Trajectory, make_eval_env, rollout

__all__ = [
    "make_eval_env",
    "rollout",
    "Trajectory",
    "episode_metrics",
    "METRIC_UNITS",
    "EVAL_SCENARIOS",
    "RANDOM_SCENARIOS",
    "STARTS",
]
