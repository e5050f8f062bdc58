"""Evaluation: metrics (and, next, the rollout and scenario runner)."""
