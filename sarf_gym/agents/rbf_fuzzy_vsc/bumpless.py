"""Bumpless transfer of a structural change of the controller's model into its output.

When a learned model changes structure (a neuron is born or pruned, another neuron takes over), its output
at the current state jumps, and so would the torque. :class:`BumplessBlend` keeps an offset equal to
"output before the change minus output after it" and lets it decay geometrically, ``exp(-1 / steps)``
per control step, so the change enters the output over about ``steps`` steps. Between changes the offset
only decays: the output converges to the model's own output, and once the offset has decayed they are
equal (the blend leaves the steady output unchanged).
"""

from __future__ import annotations

import math

__all__ = ["BumplessBlend"]


class BumplessBlend:
    """A decaying 3-vector offset; ``steps`` (> 0) is its time constant in control steps."""

    def __init__(self, steps: float = 20.0):
        if isinstance(steps, bool) or not isinstance(steps, (int, float)) or not (math.isfinite(steps) and steps > 0):
            raise ValueError(f"blend steps must be a finite number > 0, got {steps!r}")
        self.steps = float(steps)
        self.decay = math.exp(-1.0 / self.steps)
        self.reset()

    def reset(self) -> None:
        self.offset = (0.0, 0.0, 0.0)

    def step(self, output, jump=None):
        """Decay the offset, add ``jump`` (before minus after, if a change happened this step), and return
        ``output + offset`` as a tuple of floats."""
        k = self.decay
        o = self.offset
        if jump is None:
            o = (o[0] * k, o[1] * k, o[2] * k)
        else:
            o = (o[0] * k + jump[0], o[1] * k + jump[1], o[2] * k + jump[2])
        self.offset = o
        return output[0] + o[0], output[1] + o[1], output[2] + o[2]
