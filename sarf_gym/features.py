"""Tracking-error features for learning agents, computed from the standard 15-entry observation.

One function, :func:`tracking_features`, serves both sides of the formulation:

- the env option ``tracking_features=True`` (single and batched env) appends them to the observation it
  returns in training;
- a trained agent (:class:`sarf_gym.agents.rl.SB3Agent`) computes them itself at evaluation from the
  standard observation and its own previous action, so that every agent is evaluated on the same env and
  sees nothing another agent could not compute.

The features are computed from the float32 observation (what any agent receives), in float64, and
returned as float32: the env option and the agent give the same bits. With ``e = q - q_d`` and
``e' = q' - q_d'`` (from the observation, noise included)::

    [obs (15), e (3), e' (3), tanh(e / s_e) (3), tanh(e' / s_v) (3), previous action (3, optional)]

The ``tanh`` entries zoom on small errors (``s_e = 0.02`` rad by default), which input normalisation alone
cannot do for a signal that spans 1e-3 to 1.
"""

from __future__ import annotations

import numpy as np

__all__ = ["tracking_features", "feature_size", "feature_bounds", "observation_options", "OBS_SIZE",
           "OBSERVATION_OPTIONS"]

OBS_SIZE = 15
#: The env options that shape what a policy observes (recorded with a trained agent).
OBSERVATION_OPTIONS = ("tracking_features", "feature_scales", "observe_previous_action")


def observation_options(config) -> dict:
    """The observation options of a :class:`~sarf_gym.scenarios.ScaraRRPConfig`, as plain JSON values."""
    return {"tracking_features": bool(config.tracking_features), "feature_scales": list(config.feature_scales),
            "observe_previous_action": bool(config.observe_previous_action)}


def feature_size(previous_action: bool) -> int:
    """Length of the observation with the features (27, or 30 with the previous action)."""
    return OBS_SIZE + 12 + (3 if previous_action else 0)


def tracking_features(obs, previous_action=None, scales=(0.02, 0.2)) -> np.ndarray:
    """The featured observation of ``obs`` (shape ``(..., 15)``), float32, shape ``(..., feature_size)``.

    ``previous_action`` (shape ``(..., 3)``, the agent's previous clipped action; zeros before its first)
    is appended when given; ``scales`` are ``(s_e, s_v)``.
    """
    x = np.asarray(obs, dtype=np.float32)
    if x.shape[-1:] != (OBS_SIZE,):
        raise ValueError(f"tracking_features needs observations of {OBS_SIZE} entries, got shape {x.shape}")
    x = x.astype(np.float64)
    e = x[..., 0:3] - x[..., 6:9]
    ed = x[..., 3:6] - x[..., 9:12]
    parts = [x, e, ed, np.tanh(e / scales[0]), np.tanh(ed / scales[1])]
    if previous_action is not None:
        parts.append(np.broadcast_to(np.asarray(previous_action, dtype=np.float64), e.shape))
    return np.concatenate(parts, axis=-1).astype(np.float32)


def feature_bounds(low: np.ndarray, high: np.ndarray, previous_action: bool) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the featured observation from those of the standard one (``low``, ``high`` of shape (15,))."""
    e_high = np.maximum(np.abs(low[0:3] - high[6:9]), np.abs(high[0:3] - low[6:9]))
    ed_high = high[3:6] + high[9:12]
    unit = np.ones(3)
    hi = [high, e_high, ed_high, unit, unit] + ([unit] if previous_action else [])
    lo = [low, -e_high, -ed_high, -unit, -unit] + ([-unit] if previous_action else [])
    return np.concatenate(lo), np.concatenate(hi)
