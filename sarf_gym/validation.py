"""Checks of per-joint parameters, shared by the env options, the fuzzy gain and the agents."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["three_positive", "three_non_negative"]


def _three(name: str, value, allow_zero: bool) -> tuple[float, float, float]:
    bound = ">= 0" if allow_zero else "> 0"
    try:
        values = (float(value),) * 3 if np.ndim(value) == 0 else tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or 3 numbers {bound}, got {value!r}") from None
    ok = all(math.isfinite(v) and (v >= 0 if allow_zero else v > 0) for v in values)
    if len(values) != 3 or not ok:
        raise ValueError(f"{name} must be a number or 3 finite numbers {bound}, got {value!r}")
    return values


def three_positive(name: str, value) -> tuple[float, float, float]:
    """``value`` as 3 floats > 0 (a single number applies to every joint); a ValueError names ``name``."""
    return _three(name, value, allow_zero=False)


def three_non_negative(name: str, value) -> tuple[float, float, float]:
    """``value`` as 3 floats >= 0 (a single number applies to every joint)."""
    return _three(name, value, allow_zero=True)
