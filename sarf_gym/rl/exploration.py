"""A falling ceiling on a PPO policy's exploration noise: ``log_std_ceiling`` in a PPO YAML (ours, not a zoo key).

SB3's PPO learns one state-independent ``log_std`` per action dimension. With the ceiling
``{start: c0, end: c1}``, before each rollout the training clips it to

    c(f) = c0 + (c1 - c0) f,      f = agent steps done / agent steps of the training,

so that the rollouts explore as the policy chose up to the ceiling, and no more. Why: a price on the
action's change (``reward_weights["variation"]``, ``Σ|u - u_prev|``) sees the policy's mean through the
noise added to it. With white noise of std s on every action, ``E|d + n|`` of a mean zigzag ``d`` much
smaller than s grows as ``d² / s``: the price mostly prices the noise and a small zigzag of the mean only
to second order. The trained policies' final std (about 0.02 of the torque limit) is as large as their
mean's swings where they chatter (``docs/tried.md#tried-wide``), and starting with less noise does not learn at all;
a ceiling that falls late keeps the early exploration and lets the price see the mean at the end.

The clip acts on the parameter between PPO's updates (the optimiser's state is kept), before the rollout
that the next update learns from, so that every rollout is collected, and its log-probabilities taken,
under the clipped noise. The evaluation is deterministic and never sees it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch as th
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["LogStdCeiling", "LogStdCeilingCallback"]


@dataclass(frozen=True)
class LogStdCeiling:
    """The ceiling's ``start`` and ``end`` (natural log of the std, in the action's units), ``end <= start``."""

    start: float
    end: float

    @classmethod
    def from_config(cls, value) -> LogStdCeiling:
        """From the YAML's ``{start: c0, end: c1}``, or a ValueError naming the value and what is allowed."""
        allowed = "a mapping {start: c0, end: c1} of finite numbers with end <= start"
        if not isinstance(value, Mapping) or set(value) != {"start", "end"}:
            raise ValueError(f"log_std_ceiling must be {allowed}, got {value!r}")
        numbers = {}
        for key in ("start", "end"):
            v = value[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"log_std_ceiling's {key} must be a finite number, got {v!r} ({allowed})")
            numbers[key] = float(v)
        if numbers["end"] > numbers["start"]:
            raise ValueError(
                f"log_std_ceiling's end ({numbers['end']}) is above its start ({numbers['start']}): it must be {allowed}"
            )
        return cls(**numbers)

    def at(self, fraction: float) -> float:
        """The ceiling after ``fraction`` (0 to 1) of the training."""
        return self.start + (self.end - self.start) * min(max(fraction, 0.0), 1.0)


class LogStdCeilingCallback(BaseCallback):
    """Clips the policy's ``log_std`` to ``ceiling.at(num_timesteps / total_timesteps)`` before each rollout."""

    def __init__(self, ceiling: LogStdCeiling, total_timesteps: int):
        super().__init__()
        self.ceiling = ceiling
        self.total_timesteps = int(total_timesteps)

    def _on_training_start(self) -> None:
        log_std = getattr(self.model.policy, "log_std", None)
        if not isinstance(log_std, th.nn.Parameter) or getattr(self.model.policy, "use_sde", False):
            raise ValueError("log_std_ceiling needs a policy with one learned log_std per action (PPO's Gaussian without gSDE)")

    def _on_rollout_start(self) -> None:
        ceiling = self.ceiling.at(self.model.num_timesteps / self.total_timesteps)
        with th.no_grad():
            self.model.policy.log_std.clamp_(max=ceiling)

    def _on_step(self) -> bool:
        return True
